"""The evaluation's runs: a classifier and the scene pipeline scored against labelled data.

`evaluate(config, run)` (what `python evaluate.py` does) scores synthetic test splits, real objects
cut out by their labels (oracle segmentation, through the pipeline's confidence loop) and whole
scenes end to end, and writes the report. Scenes go through the pipeline's own stages
(`pipeline.scene.segment`, `process_segmented`), each cloud read, downsampled and segmented once.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evaluation import report
from evaluation.labels import (
    OTHER,
    LabelledObject,
    Manifest,
    object_points,
    parse_labels,
    read_manifest,
)
from evaluation.metrics import (
    grasp_metrics,
    match,
    object_metrics,
    scene_metrics,
    summary,
)
from model.inference import calibrate, recipe_split, versions
from pipeline import checks
from pipeline.classify import classify_object, load_classifier, up_frame
from pipeline.io import Cloud, in_metres, read_cloud
from pipeline.scene import PipelineSpec, SegmentedScene, downsample, process_segmented, segment
from pipeline.segmentation import (
    SceneSegments,
    cloud_frame,
    facing_position,
    frame_up,
    no_sensor_recorded,
    point_spacing,
)
from shapes import InputError
from shapes.dataset import load_split
from shapes.kinds import OPEN_SET_CLASSES


class SceneCache:
    """Clouds read and downsampled once, as the pipeline does, and each scene segmented once."""

    def __init__(self, spec: PipelineSpec):
        self.spec = spec
        self._clouds: dict = {}
        self._specs: dict = {}
        self._segmented: dict = {}

    def cloud(self, path) -> Cloud:
        if path not in self._clouds:
            self._clouds[path] = downsample(in_metres(read_cloud(path), self.spec.units), self.spec)
        return self._clouds[path]

    def spec_of(self, path) -> PipelineSpec:
        """The pipeline's parameters at the point spacing of the cloud at `path`, as `segment`
        scales them (PipelineSpec.length_scale): the scale its segmentation took where the scene
        was segmented, measured otherwise."""
        if path not in self._specs:
            found = self._segmented.get(path)
            factor = (found.length_scale if isinstance(found, SegmentedScene)
                      else self.spec.length_scale(point_spacing(self.cloud(path).points)))
            self._specs[path] = self.spec.scaled(factor)
        return self._specs[path]

    def segmented(self, key, cloud: Cloud) -> SegmentedScene:
        """The downsampled `cloud` segmented (once per `key`); InputError where it has no
        support surface."""
        if key not in self._segmented:
            try:
                self._segmented[key] = segment(cloud, self.spec, downsampled=True)
            except InputError as error:
                self._segmented[key] = error
        found = self._segmented[key]
        if isinstance(found, InputError):
            raise found
        return found

    def frame(self, path, labels: tuple[int, int] | None) -> tuple[np.ndarray, str, np.ndarray]:
        """The scene's "up", where it came from and the viewpoint its normals face: its support
        plane's normal ("plane"), or its frame's (`frame_up`: "camera" or "z_up") when the cloud
        has no support plane or the object is the whole cloud (labels None: a single object cut
        out of its scene)."""
        segments = self._scene_segments(path, labels)
        if segments is not None:
            return segments.up, segments.up_from, segments.viewpoint
        (up, frame), cloud = self._cutout_up(path), self.cloud(path)
        viewpoint = cloud.viewpoint
        if no_sensor_recorded(frame, viewpoint):
            viewpoint = facing_position(cloud.points, [], up,
                                        self.spec_of(path).scene.normal_radius)
        return up, frame, viewpoint

    def upright(self, path, labels: tuple[int, int] | None) -> np.ndarray:
        """The object's points (labels as in a manifest) in the frame of its scene's "up"."""
        cloud = self.cloud(path)
        segments = self._scene_segments(path, labels)
        up = segments.up if segments is not None else self._cutout_up(path)[0]
        return cloud.points[object_points(cloud, labels)] @ up_frame(up).T

    def _scene_segments(self, path, labels: tuple[int, int] | None) -> SceneSegments | None:
        """The segmentation of the scene an object (`labels`) lies in; None for an object that
        is the whole cloud, or in a cloud with no support surface."""
        if labels is None:
            return None
        try:
            return self.segmented(path, self.cloud(path)).segments
        except InputError:
            return None

    def _cutout_up(self, path) -> tuple[np.ndarray, str]:
        """"Up" in a cloud read as one cut out of its scene, and its frame (`cloud_frame`): settings
        no point spacing scales, so the cloud's is not measured for them."""
        scene, cloud = self.spec.scene, self.cloud(path)
        frame = cloud_frame(cloud.points, cloud.viewpoint, scene.frame)
        return frame_up(frame, scene.camera_pitch_deg), frame


def config_paths(value) -> list[Path]:
    """A config value that is a path, a list of paths or null, as a list."""
    from omegaconf import ListConfig

    if value is None:
        return []
    if isinstance(value, list | tuple | ListConfig):
        return [Path(v) for v in value]
    return [Path(value)]


def progress(unit):
    """A progress bar over items, shown on a terminal only."""
    import sys

    from tqdm import tqdm

    return lambda items: tqdm(items, unit=unit, disable=not sys.stderr.isatty())


def score_splits(classifier, paths: list[Path], size: int) -> dict:
    """Synthetic test splits (files, or the recipe's own test split when none is given)."""
    known = tuple(classifier.record["classes"])
    if paths:
        loaded = []
        for path in paths:
            if path.suffix != ".npz":
                raise InputError(f"test={path}: expected a split file DIR/SPLIT.npz")
            voxels, labels, classes = load_split(path.parent, path.stem)
            if tuple(classes) != known:
                raise InputError(f"{path}: classes {classes} differ from the classifier's {known}")
            loaded.append((voxels, labels))
        voxels = np.concatenate([v for v, _ in loaded])
        labels = np.concatenate([lab for _, lab in loaded])
        sources = [str(p) for p in paths]
    else:
        split = recipe_split(classifier.record, "test", size)
        voxels, labels, sources = split.voxels, split.labels, ["generated: the recipe's test"]
    probabilities = classifier.grids(voxels)
    true = [known[i] for i in labels]
    predicted = [known[i] for i in probabilities.argmax(axis=1)]
    return summary(true, predicted, probabilities, known) | {"sources": sources}


def classify_objects(objects: list[LabelledObject], classifier, cache: SceneCache,
                     progress=None) -> tuple[list[dict], list[str]]:
    """Oracle segmentation: each object's points cut out by its labels, in its scene's "up"
    frame, through the pipeline's confidence loop (`pred` is `unknown` for an object it sent to
    recovery, a rejected one included). One row per object, one message per object that could
    not be read."""
    rows, problems = [], []
    for item in progress(objects) if progress else objects:
        try:
            cloud = cache.cloud(item.cloud)
            index = object_points(cloud, item.labels)
            if len(index) < 2:
                raise InputError(f"{item.cloud}: {len(index)} point in labels {item.labels_text}")
            up, up_from, viewpoint = cache.frame(item.cloud, item.labels)
            decision = classify_object(cloud.points[index], up, classifier,
                                       cache.spec_of(item.cloud).parts, viewpoint)
        except InputError as error:
            problems.append(f"{item.cloud.name} {item.labels_text}: {error}")
            continue
        rows.append({"cloud": str(item.cloud), "labels": item.labels_text, "true": item.kind,
                     "pred": decision.label, "confidence": decision.confidence,
                     **probability_columns(decision.probabilities),
                     "iterations": decision.iterations, "recovery": decision.recovery,
                     "rejected": decision.rejected, "score": decision.score,
                     "n_points": len(index), "up": up_from, "note": item.note})
    return rows, problems


def probability_columns(probabilities) -> dict:
    """{class: probability}: the four classes, and `other` from a model trained with negatives."""
    return dict(zip(OPEN_SET_CLASSES, map(float, probabilities), strict=False))


@dataclass
class LabelledScene:
    """A downsampled cloud with its labelled objects: (class, indices into the cloud) each; `key`
    names it in the SceneCache."""

    name: str
    key: object
    cloud: Cloud
    objects: list[tuple[str, np.ndarray]]


def labelled_scenes(manifest: Manifest, cache: SceneCache) -> tuple[
        list[LabelledScene], list[str]]:
    """The manifest's scene clouds (those with LO-HI labels), each with all its objects. A scene
    whose truth is incomplete (a bad row, an object that cannot be cut out) is not evaluated:
    its precision would count a real object as a false cluster."""
    by_cloud: dict[Path, list[LabelledObject]] = {}
    for item in manifest.objects:
        if item.labels is not None:
            by_cloud.setdefault(item.cloud, []).append(item)
    scenes, problems = [], []
    for path, items in by_cloud.items():
        if path in manifest.incomplete:
            problems.append(f"{path.name}: scene not evaluated: a manifest row of it is bad")
            continue
        try:
            cloud = cache.cloud(path)
            truths = [(item.kind, object_points(cloud, item.labels)) for item in items]
        except InputError as error:
            problems.append(f"{path.name}: scene not evaluated: {error}")
            continue
        scenes.append(LabelledScene(path.name, path, cloud, truths))
    return scenes, problems


def evaluate_scenes(scenes: list[LabelledScene], classifier, cache: SceneCache,
                    progress=None) -> tuple[list[dict], list[dict], list[str]]:
    """Each scene end to end through the pipeline, its objects matched to the labelled ones.

    Rows per labelled object (found, IoU, predicted class) and per scene (clusters, matched,
    over- and under-segmented), and one message per scene the pipeline rejected.
    """
    object_rows, scene_rows, problems = [], [], []
    for scene in progress(scenes) if progress else scenes:
        try:
            result, arrays = process_segmented(cache.segmented(scene.key, scene.cloud),
                                               classifier, cache.spec)
        except InputError as error:
            problems.append(f"{scene.name}: {error}")
            continue
        found = [np.flatnonzero(arrays["object_of"] == o["id"]) for o in result["objects"]]
        matching = match(found, [index for _, index in scene.objects])
        for (kind, index), cluster, iou in zip(scene.objects, matching.found_of, matching.iou,
                                               strict=True):
            item = result["objects"][cluster] if cluster >= 0 else None
            object_rows.append({"scene": scene.name, "true": kind, "n_points": len(index),
                                "found": bool(cluster >= 0), "iou": float(iou),
                                "pred": item["class"] if item else "",
                                "confidence": item["confidence"] if item else float("nan"),
                                **grasp_columns(item)})
        scene_rows.append({"scene": scene.name, "objects": len(scene.objects),
                           "clusters": len(found), "matched": int((matching.found_of >= 0).sum()),
                           "over": matching.over, "under": matching.under,
                           "seconds": sum(result["timings_s"].values())})
    return object_rows, scene_rows, problems


def grasp_columns(item: dict | None) -> dict:
    """A matched object's grasp outcome (pipeline.grasp_checks.grasp_fields): `grasp` accepted or
    the reason there is none (`missed`: no cluster), `proposed`: whether its best candidate
    passed the scan checks first time (or the reason it failed; empty: nothing proposed),
    `tried` candidates, and each accepted pad's evidence."""
    if item is None:
        return {"grasp": "missed", "proposed": "", "tried": 0, "pads": ""}
    grasp, rejected = item["grasp"], item["grasp_rejected"]
    candidates = (grasp or rejected)["candidates"]
    proposed = (candidates["best_failed"] or "passed") if candidates["tried"] else ""
    return {"grasp": "accepted" if grasp else rejected["reason"], "proposed": proposed,
            "tried": candidates["tried"], "pads": "+".join(grasp["pads"]) if grasp else ""}


def synthetic_scenes(count: int, seed: int, spec: PipelineSpec) -> list[LabelledScene]:
    """Generated scenes (shapes.scenes: three objects apart) with their objects as labelled
    ones."""
    from shapes.scenes import APART, make_scene

    scenes = []
    for number in range(count):
        scene = make_scene(np.random.default_rng([seed, number]), APART)
        cloud = downsample(Cloud(scene.points, {"object_id": scene.object_id},
                                 scene.cameras.mean(axis=0), f"scene{number}"), spec)
        ids = cloud.fields["object_id"]
        scenes.append(LabelledScene(f"scene{number}", ("generated", seed, number), cloud, [
            (p.kind, np.flatnonzero(ids == k)) for k, p in enumerate(scene.primitives, start=1)]))
    return scenes


def check_settings(config) -> None:
    """`configs/evaluate.yaml`'s own values (the pipeline's are PipelineSpec's): a bad one fails
    before any work."""
    checks.flag("calibrate", config.calibrate)
    checks.count("calibration_size", config.calibration_size)
    checks.count("wrong_examples", config.wrong_examples, least=0)
    for name, least in (("test_size", 1), ("scenes", 0), ("seed", 0)):
        checks.count(f"synthetic.{name}", config.synthetic[name], least)


def evaluate(config, run: Path) -> dict:
    """What `configs/evaluate.yaml` asks for: the metrics, the report written into `run`."""
    check_settings(config)
    spec = PipelineSpec.from_config(config)
    classifier = load_classifier(config.checkpoint, config.rejector, config.symmetric)
    metrics = {"checkpoint": str(config.checkpoint), "versions": versions(),
               "seed": config.synthetic.seed}
    if config.calibrate:
        metrics["calibration"] = calibrate(classifier, config.calibration_size)
    metrics["temperature"] = classifier.temperature  # every probability reported is softened by it
    tests, manifests = config_paths(config.test), config_paths(config.real)
    generated = not tests and not manifests
    if tests or generated:
        metrics["test"] = score_splits(classifier, tests, config.synthetic.test_size)
    cache = SceneCache(spec)
    object_rows, problems, scenes = [], [], []
    for manifest in manifests:
        labelled = read_manifest(manifest)
        rows, unread = classify_objects(labelled.objects, classifier, cache, progress("object"))
        found, unread_scenes = labelled_scenes(labelled, cache)
        object_rows += rows
        scenes += found
        problems += labelled.problems + unread + unread_scenes
    if manifests:
        metrics["objects"] = object_metrics(object_rows)
    if generated:
        scenes = synthetic_scenes(config.synthetic.scenes, config.synthetic.seed, spec)
    scene_object_rows, scene_rows, rejected = evaluate_scenes(scenes, classifier, cache,
                                                              progress("scene"))
    problems += rejected
    if scenes:
        metrics["scenes"] = scene_metrics(scene_object_rows, scene_rows)
        metrics["grasps"] = grasp_metrics(scene_object_rows)
    metrics["problems"] = problems
    wrong = [r for r in object_rows if r["true"] != OTHER and r["pred"] != r["true"]]
    pictures = []
    for row in wrong[:config.wrong_examples]:
        points = cache.upright(Path(row["cloud"]), parse_labels(row["labels"]))
        pictures.append((f"{Path(row['cloud']).stem} {row['labels']}: {row['true']} -> "
                         f"{row['pred']} ({row['confidence']:.2f})", points))
    report.write_report(run, config, metrics, object_rows, scene_object_rows, scene_rows, problems,
                 pictures)
    return metrics
