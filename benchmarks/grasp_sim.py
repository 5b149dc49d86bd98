"""Every grasp tried in simulation: generated tabletop scenes with ground truth (shapes.scenes),
scanned by the virtual depth camera, run through the whole pipeline, and each object's chosen
grasp tried in MuJoCo (graspsim), beside three baselines on the same objects: the oracle (the same
grasp rules on the true primitive), a random antipodal pair on the object's observed points, and
the recovery bounding-box grasp of those points.

    python -m benchmarks.grasp_sim scenes=N seed=S [checkpoint=default] [trial.friction=0.5]
                                   [sensor=recorded|unrecorded]

`sensor=unrecorded` gives the pipeline the clouds without the camera's position, as a world
frame often stores them: it places the sensor itself (`pipeline.segmentation.facing_position`).
An object the pipeline did not find (no cluster matches it at IoU >= 0.5, or the pipeline gave up
on its scene) has no grasp proposed.
An object is graspable when the oracle finds a pair of its true shape within the gripper's opening;
success rates are over the graspable objects, and for the others the table gives how often each
method rightly proposed nothing. Writes trials.csv (one row per object and method), table.md
(success per method with its 95 % Wilson interval, per class, per pose, per failure reason; how
well force closure on the true mesh predicts the outcome), strip.png (the final state of some of
the pipeline's trials) and grasp_sim.json; prints the table and last
`grasp_success=X oracle_success=Y random_success=Z n=K` (n: graspable objects).
"""

import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from evaluation.metrics import match, wilson_interval
from evaluation.report import markdown_table, write_csv, write_text
from graspsim.closure import centre_of_mass, check_grasp
from graspsim.picture import picture
from graspsim.proposals import oracle_grasp, random_antipodal, recovery_grasp
from graspsim.trial import REASONS, TrialSpec, run_trial
from model.figures import pyplot, save_figure
from pipeline import checks
from pipeline.classify import load_classifier
from pipeline.grasping import Grasp
from pipeline.io import Cloud
from pipeline.scene import PipelineSpec, downsample, process_segmented, segment
from shapes import CLASSES, InputError, run_entry_point
from shapes.atomic import write_json
from shapes.scenes import Scene, SceneSpec, make_scene
from shapes.settings import build

METHODS = ("pipeline", "oracle", "random", "recovery")


def scene_trials(scene: Scene, number: int, classifier, spec: PipelineSpec,
                 trial: TrialSpec, rng: np.random.Generator,
                 recorded: bool = True) -> tuple[list[dict], list]:
    """One row per (object, method) of a scanned scene, and the pipeline's trials (for pictures).
    Not `recorded`: the pipeline is not told where the camera stood (the baselines are)."""
    camera = scene.cameras[0]
    cloud = downsample(Cloud(scene.points, {"object_id": scene.object_id},
                             camera if recorded else np.zeros(3), f"scene{number}"), spec)
    try:
        result, arrays = process_segmented(segment(cloud, spec, downsampled=True), classifier,
                                           spec)
        found = [np.flatnonzero(arrays["object_of"] == item["id"]) for item in result["objects"]]
    except InputError:  # the pipeline gave up on the scene (no support surface): nothing found
        result, found = {"objects": []}, []
    ids = cloud.fields["object_id"]
    truth = [np.flatnonzero(ids == k) for k in range(1, len(scene.primitives) + 1)]
    matched = match(found, truth).found_of
    rows, shown = [], []
    for index, primitive in enumerate(scene.primitives):
        observed = cloud.points[truth[index]]
        item = result["objects"][matched[index]] if matched[index] >= 0 else None
        proposals = {
            "pipeline": _result_grasp(item["grasp"]) if item and item["grasp"] else None,
            "oracle": oracle_grasp(scene.primitives, index, centre_of_mass(primitive.mesh()),
                                   spec.gripper, spec.grasp_checks),
            "random": random_antipodal(observed, camera, rng, spec.gripper),
            "recovery": recovery_grasp(observed, spec.gripper) if len(observed) >= 4 else None}
        graspable = proposals["oracle"] is not None
        for method, grasp in proposals.items():
            done = run_trial(scene.primitives, index, grasp, spec.gripper, trial)
            closure = None if grasp is None else check_grasp(grasp, primitive, trial.friction)
            rows.append({
                "scene": number, "object": index, "kind": primitive.kind,
                "pose": scene.poses[index],
                "size": round(float(primitive.dims.max()), 4), "observed": len(observed),
                "graspable": graspable, "found": item is not None,
                "declined": _declined(method, item, grasp),
                "predicted": item["class"] if item else "",
                "method": method, "success": done.result.success,
                "reason": done.result.reason or "",
                "collided_with": done.result.collided_with,
                "rise": round(done.result.object_rise, 4),
                "drift": round(done.result.drift, 4),
                "width": "" if grasp is None else round(grasp.width, 4),
                "force_closure": "" if closure is None else closure.force_closure,
                "com_distance": "" if closure is None else round(closure.com_distance, 4),
                "cpu_s": round(done.result.cpu_s, 3)})
            if method == "pipeline" and grasp is not None:
                shown.append(done)
    return rows, shown


def _declined(method: str, item: dict | None, grasp: Grasp | None) -> str:
    """Why the pipeline proposed no grasp: `not_found` (segmentation) or its scan checks' reason."""
    if method != "pipeline" or grasp is not None:
        return ""
    return item["grasp_rejected"]["reason"] if item else "not_found"


def _result_grasp(grasp: dict) -> Grasp:
    """A result.json grasp as a pipeline.grasping.Grasp."""
    return Grasp(np.array(grasp["points"]), np.array(grasp["normals"]), grasp["width"],
                 grasp["score"], np.array(grasp["approach"]))


def rates(rows: list[dict], by: str | None = None) -> dict:
    """Success rate with its 95 % Wilson interval per method (and per value of column `by`), over
    the graspable objects."""
    out = {}
    for method in METHODS:
        mine = [r for r in rows if r["method"] == method and r["graspable"]]
        groups = {None: mine} if by is None else {
            value: [r for r in mine if r[by] == value] for value in sorted({r[by] for r in mine})}
        for value, group in groups.items():
            wins = sum(r["success"] for r in group)
            low, high = wilson_interval(wins, len(group))
            key = method if by is None else (method, value)
            out[key] = {"n": len(group), "success": wins / len(group) if group else float("nan"),
                        "low": low, "high": high}
    return out


def declined(rows: list[dict]) -> dict:
    """Per method, of the objects the gripper cannot hold (no pair of the true shape within its
    opening), the fraction it proposed no grasp for (as it should)."""
    out = {}
    for method in METHODS:
        mine = [r for r in rows if r["method"] == method and not r["graspable"]]
        out[method] = {"n": len(mine), "declined": float(np.mean(
            [r["reason"] == "no_grasp" for r in mine])) if mine else float("nan")}
    return out


def closure_agreement(rows: list[dict]) -> dict:
    """How well force closure on the true mesh predicts the simulated outcome, over the trials
    that had a grasp: P(success | closure), P(success | no closure) and the agreement."""
    tried = [r for r in rows if r["force_closure"] != ""]
    closed = [r["success"] for r in tried if r["force_closure"]]
    open_ = [r["success"] for r in tried if not r["force_closure"]]
    agree = sum(r["success"] == r["force_closure"] for r in tried)
    return {"n": len(tried), "closure": len(closed),
            "success_if_closure": float(np.mean(closed)) if closed else float("nan"),
            "success_if_not": float(np.mean(open_)) if open_ else float("nan"),
            "agreement": agree / len(tried) if tried else float("nan")}


def tables(rows: list[dict]) -> str:
    """The markdown tables of the run."""
    overall = rates(rows)
    parts = ["Success per method over the graspable objects (95 % Wilson interval):",
             markdown_table(
        ["method", "trials", "success", "95 % interval"],
        [[m, f["n"], f"{f['success']:.3f}", f"{f['low']:.3f}-{f['high']:.3f}"]
         for m, f in overall.items()])]
    for column, values in (("kind", CLASSES), ("pose", sorted({r["pose"] for r in rows}))):
        if values == [""]:
            continue
        grouped = rates(rows, column)
        parts += [f"Success per {column}:", markdown_table(
            [column, *METHODS], [[v, *(_cell(grouped.get((m, v))) for m in METHODS)]
                                 for v in values])]
    reasons = [[reason, *(sum(r["reason"] == reason for r in rows
                              if r["method"] == m and r["graspable"]) for m in METHODS)]
               for reason in REASONS]
    parts += ["Failures per reason (trials on graspable objects):",
              markdown_table(["reason", *METHODS], reasons)]
    beyond = declined(rows)
    parts += ["Objects the gripper cannot hold (no pair of the true shape within its opening): "
              f"{beyond['pipeline']['n']}; no grasp proposed for them: " + ", ".join(
                  f"{m} {f['declined']:.2f}" for m, f in beyond.items() if f["n"])]
    agreement = closure_agreement(rows)
    parts += ["Force closure on the true mesh as a predictor of the simulated outcome "
              f"({agreement['n']} trials with a grasp, {agreement['closure']} closure): "
              f"success {agreement['success_if_closure']:.3f} when closure, "
              f"{agreement['success_if_not']:.3f} when not; agreement "
              f"{agreement['agreement']:.3f}."]
    return "\n\n".join(parts)


def _cell(figures: dict | None) -> str:
    if not figures or not figures["n"]:
        return "-"
    return f"{figures['success']:.2f} ({figures['n']})"


def summary_line(rows: list[dict]) -> str:
    overall = rates(rows)
    return (f"grasp_success={overall['pipeline']['success']:.4f} "
            f"oracle_success={overall['oracle']['success']:.4f} "
            f"random_success={overall['random']['success']:.4f} "
            f"n={overall['pipeline']['n']}")


def write_strip(path: Path, trials: list, columns: int = 4) -> None:
    """The final states of `trials`, in rows of `columns` pictures with their outcome."""
    plt = pyplot()
    count = len(trials)
    lines = -(-count // columns)
    figure, axes = plt.subplots(lines, columns, figsize=(3.2 * columns, 2.6 * lines),
                                squeeze=False)
    for axis in axes.ravel():
        axis.axis("off")
    for axis, trial in zip(axes.ravel(), trials, strict=False):
        axis.imshow(picture(trial, 320, 240))
        axis.set_title(trial.result.reason or "held", fontsize=9)
    save_figure(figure, path, dpi=100)


def run_benchmark(config: DictConfig, trial: TrialSpec) -> tuple[list[dict], list]:
    spec = PipelineSpec.from_config(config)
    # Each scene has a table, in the world frame (z up), where the camera's "up" does not hold.
    spec = replace(spec, scene=replace(spec.scene, no_support="refuse"))
    tabletop = build(SceneSpec, config.tabletop, "tabletop")
    checks.count("scenes", config.scenes)
    checks.count("seed", config.seed, least=0)
    checks.count("pictures", config.pictures, least=0)
    checks.choice("sensor", config.sensor, ("recorded", "unrecorded"))
    classifier = load_classifier(config.checkpoint, config.rejector, config.symmetric)
    rows, shown = [], []
    for number in range(config.scenes):
        scene = make_scene(np.random.default_rng([config.seed, number]), tabletop)
        mine, trials = scene_trials(scene, number, classifier, spec, trial,
                                    np.random.default_rng([config.seed, number, 1]),
                                    config.sensor == "recorded")
        rows += mine
        shown += trials[: max(0, config.pictures - len(shown))]
    return rows, shown


@hydra.main(version_base="1.3", config_path="../configs", config_name="grasp_sim")
def main(config: DictConfig) -> None:
    run = Path(HydraConfig.get().runtime.output_dir)
    started = time.perf_counter()
    try:
        trial = build(TrialSpec, config.trial, "trial")
        rows, shown = run_benchmark(config, trial)
    except InputError as error:
        sys.exit(f"error: {error}")
    table = tables(rows)
    run.mkdir(parents=True, exist_ok=True)
    write_csv(run / "trials.csv", rows)
    if shown:
        write_strip(run / "strip.png", shown)
    wall = round(time.perf_counter() - started, 1)
    write_json(run / "grasp_sim.json", {
        "checkpoint": str(config.checkpoint), "scenes": config.scenes, "seed": config.seed,
        "sensor": config.sensor,
        "wall_s": wall, "trial": asdict(trial),
        "success": rates(rows), "declined": declined(rows),
        "closure": closure_agreement(rows)})
    write_text(run / "table.md", f"{config.scenes} scenes, seed {config.seed}, "
               f"checkpoint={config.checkpoint} ({wall} s)\n\n{table}\n\n{summary_line(rows)}\n")
    print(table)
    print(f"results: {run} ({wall} s)")
    print(summary_line(rows))


if __name__ == "__main__":
    run_entry_point(main)
