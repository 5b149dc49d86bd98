"""Hydra entry point: evaluation of a trained classifier and of the scene pipeline.

    python evaluate.py                                   # shipped model, generated data
    python evaluate.py real=../shared/real/manifest.csv  # real objects and scenes
    python evaluate.py test=data/thesis/test.npz checkpoint=outputs/train/RUN
    python evaluate.py sweep=multirun/train/DATE [real=MANIFEST]   # compare a sweep's runs

Writes metrics.json, objects.csv, scenes.csv, confusion.csv/.md, confidences.md, report.md and
its figures into the run folder (configs/evaluate.yaml); for a sweep, comparison.csv/.md, one
figure per swept key and report.md.
"""

import json
import sys
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, ListConfig

from model.training import versions
from pipeline import report
from pipeline.classify import Classifier, up_frame
from pipeline.comparison import grouped, plot_grouped, sweep_runs, varying_keys
from pipeline.evaluation import (
    OTHER,
    SceneCache,
    calibration,
    classify_objects,
    evaluate_scenes,
    fit_temperature,
    labelled_scenes,
    object_points,
    parse_labels,
    read_manifest,
    recipe_split,
    summary,
    synthetic_scenes,
)
from pipeline.scene import PipelineSpec
from shapes import CLASSES, InputError
from shapes.dataset import load_split


def _paths(value) -> list[Path]:
    if value is None:
        return []
    return [Path(v) for v in value] if isinstance(value, list | ListConfig) else [Path(value)]


def _progress(unit):
    from tqdm import tqdm

    return lambda items: tqdm(items, unit=unit, disable=not sys.stderr.isatty())


def calibrate(classifier: Classifier, size: int) -> dict:
    """Fit the classifier's temperature on its recipe's validation split."""
    split = recipe_split(classifier.record, "val", size)
    raw = classifier.grids(split.voxels)
    classifier.temperature = fit_temperature(np.log(np.maximum(raw, 1e-30)), split.labels)
    return {"temperature": classifier.temperature, "n": len(split.labels),
            "ece_before": calibration(raw, split.labels)["ece"],
            "ece_after": calibration(classifier.grids(split.voxels), split.labels)["ece"]}


def score_splits(classifier: Classifier, paths: list[Path], size: int) -> dict:
    """Synthetic test splits (files, or the recipe's own test split when none is given)."""
    if paths:
        loaded = []
        for path in paths:
            if path.suffix != ".npz":
                raise InputError(f"test={path}: expected a split file DIR/SPLIT.npz")
            voxels, labels, classes = load_split(path.parent, path.stem)
            if tuple(classes) != CLASSES:
                raise InputError(f"{path}: classes {classes} differ from {CLASSES}")
            loaded.append((voxels, labels))
        voxels = np.concatenate([v for v, _ in loaded])
        labels = np.concatenate([lab for _, lab in loaded])
        sources = [str(p) for p in paths]
    else:
        split = recipe_split(classifier.record, "test", size)
        voxels, labels, sources = split.voxels, split.labels, ["generated: the recipe's test"]
    probabilities = classifier.grids(voxels)
    true = [CLASSES[i] for i in labels]
    predicted = [CLASSES[i] for i in probabilities.argmax(axis=1)]
    return summary(true, predicted, probabilities) | {"sources": sources}


def object_metrics(rows: list[dict]) -> dict:
    four = [r for r in rows if r["true"] != OTHER]
    others = [r for r in rows if r["true"] == OTHER]
    metrics = summary([r["true"] for r in four], [r["pred"] for r in four],
                      np.array([[r[c] for c in CLASSES] for r in four]).reshape(-1, len(CLASSES)))
    metrics["recovery"] = int(sum(r["recovery"] for r in four))
    metrics["other"] = {"n": len(others), "recovery": int(sum(r["recovery"] for r in others)),
                        "mean_confidence": float(np.mean([r["confidence"] for r in others]))
                        if others else float("nan")}
    return metrics


def scene_metrics(object_rows: list[dict], scene_rows: list[dict]) -> dict:
    found = [r for r in object_rows if r["found"]]
    four = [r for r in found if r["true"] != OTHER]
    clusters = sum(r["clusters"] for r in scene_rows)
    return {"n_scenes": len(scene_rows), "n_objects": len(object_rows),
            "detection_recall": len(found) / len(object_rows) if object_rows else float("nan"),
            "precision": len(found) / clusters if clusters else float("nan"),
            "accuracy": float(np.mean([r["pred"] == r["true"] for r in four]))
            if four else float("nan"),
            "n_clusters": clusters, "over": sum(r["over"] for r in scene_rows),
            "under": sum(r["under"] for r in scene_rows),
            "seconds_median": float(np.median([r["seconds"] for r in scene_rows]))
            if scene_rows else float("nan")}


def write_report(run: Path, config, metrics: dict, object_rows, scene_object_rows, scene_rows,
                 problems, wrong_pictures) -> None:
    columns = ["cloud", "labels", "true", "pred", "confidence", *CLASSES, "iterations",
               "recovery", "n_points", "up", "note"]
    report.write_csv(run / "objects.csv", object_rows, columns)
    report.write_csv(run / "scenes.csv", scene_rows,
                     ["scene", "objects", "clusters", "matched", "over", "under", "seconds"])
    report.write_csv(run / "scene_objects.csv", scene_object_rows,
                     ["scene", "true", "n_points", "found", "iou", "pred", "confidence"])
    confusion_rows = [{"set": name, "true": CLASSES[i], **dict(zip(CLASSES, row, strict=True))}
                      for name in ("test", "objects") if name in metrics
                      for i, row in enumerate(metrics[name]["confusion"])]
    report.write_csv(run / "confusion.csv", confusion_rows, ["set", "true", *CLASSES])
    sections = {name: report.confusion_markdown(metrics[name]["confusion"])
                for name in ("test", "objects") if name in metrics}
    report.write_text(run / "confusion.md", "".join(f"## {name}\n\n{table}\n"
                                                    for name, table in sections.items()))
    confidences = report.markdown_table(
        ["object", "true", *CLASSES, "decision"],
        [[f"{Path(r['cloud']).stem} {r['labels']}", r["true"], *(r[c] for c in CLASSES),
          r["pred"]] for r in object_rows])
    report.write_text(run / "confidences.md", "# Confidences (as the thesis' Table 4.1)\n\n"
                      + confidences)
    curves = {}
    lines = [f"# Evaluation of `{config.checkpoint}`\n"]
    if "calibration" in metrics:
        c = metrics["calibration"]
        lines.append(f"Temperature {c['temperature']:.3f}, fitted on {c['n']} validation shapes "
                     f"(ECE {c['ece_before']:.3f} -> {c['ece_after']:.3f}).\n")
    for name, title in (("test", "Synthetic test split"), ("objects", "Real objects (oracle "
                                                           "segmentation)")):
        if name not in metrics:
            continue
        block = metrics[name]
        report.plot_confusion(run / f"confusion_{name}.png", block["confusion"], name)
        curves[name] = block["calibration"]
        lines += [f"## {title}\n", f"Accuracy **{block['accuracy']:.3f}** over {block['n']}.\n",
                  sections[name], report.per_class_markdown(block["per_class"]),
                  f"![confusion](confusion_{name}.png)\n"]
    if "objects" in metrics:
        other = metrics["objects"]["other"]
        lines.append(f"`other` objects (none of the four shapes): {other['n']}, sent to "
                     f"recovery {other['recovery']}, mean confidence "
                     f"{other['mean_confidence']:.2f}. Every object's probabilities: "
                     "[confidences.md](confidences.md).\n")
    if wrong_pictures:
        report.plot_objects(run / "wrong.png", wrong_pictures)
        lines.append("Misclassified objects, seen from the side in the support plane's frame:\n"
                     "\n![wrong](wrong.png)\n")
    if "scenes" in metrics:
        s = metrics["scenes"]
        lines += ["## Scenes (end to end)\n",
                  f"{s['n_scenes']} scenes, {s['n_objects']} labelled objects: detection recall "
                  f"**{s['detection_recall']:.3f}** (IoU >= 0.5), precision {s['precision']:.3f} "
                  f"({s['n_clusters']} clusters), class accuracy of the found "
                  f"{s['accuracy']:.3f}; over-segmented {s['over']}, under-segmented "
                  f"{s['under']}; median {s['seconds_median']:.2f} s per scene.\n",
                  report.markdown_table(["scene", "objects", "clusters", "matched", "over",
                                         "under"],
                                        [[r[k] for k in ("scene", "objects", "clusters",
                                                         "matched", "over", "under")]
                                         for r in scene_rows])]
    curves = {k: v for k, v in curves.items() if v}
    if curves:
        report.plot_reliability(run / "reliability.png", curves)
        lines += ["## Calibration\n", "![reliability](reliability.png)\n"]
    if problems:
        lines += ["## Not evaluated\n", *(f"- {p}" for p in problems), ""]
    report.write_text(run / "report.md", "\n".join(lines))
    report.write_text(run / "metrics.json", json.dumps(metrics, indent=2, default=float))


def evaluate(config: DictConfig, run: Path) -> dict:
    spec = PipelineSpec.from_config(config)
    classifier = Classifier(config.checkpoint)
    metrics = {"checkpoint": str(config.checkpoint), "versions": versions(),
               "seed": config.synthetic.seed}
    if config.calibrate:
        metrics["calibration"] = calibrate(classifier, config.calibration_size)
    tests, manifests = _paths(config.test), _paths(config.real)
    generated = not tests and not manifests
    if tests or generated:
        metrics["test"] = score_splits(classifier, tests, config.synthetic.test_size)
    cache = SceneCache(spec, config.camera_pitch_deg)
    object_rows, problems, scenes = [], [], []
    for manifest in manifests:
        objects, bad_rows = read_manifest(manifest)
        rows, unread = classify_objects(objects, classifier, cache, _progress("object"))
        found, unread_scenes = labelled_scenes(objects, cache)
        object_rows += rows
        scenes += found
        problems += bad_rows + unread + unread_scenes
    if manifests:
        metrics["objects"] = object_metrics(object_rows)
    if generated:
        scenes = synthetic_scenes(config.synthetic.scenes, config.synthetic.seed,
                                  spec.voxel_size)
    scene_object_rows, scene_rows, rejected = evaluate_scenes(scenes, classifier, spec,
                                                              _progress("scene"))
    problems += rejected
    if scenes:
        metrics["scenes"] = scene_metrics(scene_object_rows, scene_rows)
    metrics["problems"] = problems
    wrong = [r for r in object_rows if r["true"] != OTHER and r["pred"] != r["true"]]
    pictures = []
    for row in wrong[:config.wrong_examples]:
        cloud, labels = cache.cloud(Path(row["cloud"])), parse_labels(row["labels"])
        up, _ = cache.up(Path(row["cloud"]), labels)
        points = cloud.points[object_points(cloud, labels)] @ up_frame(up).T
        pictures.append((f"{Path(row['cloud']).stem} {row['labels']}: {row['true']} -> "
                         f"{row['pred']} ({row['confidence']:.2f})", points))
    write_report(run, config, metrics, object_rows, scene_object_rows, scene_rows, problems,
                 pictures)
    return metrics


def compare(config: DictConfig, run: Path) -> list[dict]:
    """A sweep's runs side by side; with real=, each finished run's accuracy on the real
    objects (oracle segmentation)."""
    rows = sweep_runs(config.sweep)
    spec = PipelineSpec.from_config(config)
    manifests = _paths(config.real)
    objects = [o for m in manifests for o in read_manifest(m)[0]]
    cache = SceneCache(spec, config.camera_pitch_deg)
    for row in rows:
        if objects and row["status"] == "ok":
            classifier = Classifier(Path(config.sweep) / row["run"])
            found, _ = classify_objects(objects, classifier, cache, _progress("object"))
            four = [r for r in found if r["true"] != OTHER]
            row["real_accuracy"] = float(np.mean([r["pred"] == r["true"] for r in four]))
    keys = varying_keys(rows)
    columns = ["run", "status", *keys, "val_accuracy", "test_accuracy", "time_to_target_s",
               "train_samples_per_s", "wall_s", *(["real_accuracy"] if objects else [])]
    report.write_csv(run / "comparison.csv", rows, columns)
    table = report.markdown_table(columns, [[r.get(c, "") for c in columns] for r in rows])
    report.write_text(run / "comparison.md", table)
    lines = [f"# Sweep {config.sweep}\n", f"{len(rows)} runs, "
             f"{sum(r['status'] == 'ok' for r in rows)} finished.\n", table]
    for key in (k for k in keys if k != "seed"):
        if grouped(rows, key):
            plot_grouped(run / f"by_{key}.png", rows, key)
            lines.append(f"![test accuracy by {key}](by_{key}.png)\n")
    for row in rows:
        if row.get("confusion"):
            lines += [f"## Run {row['run']}: {row['overrides']}\n",
                      report.confusion_markdown(row["confusion"])]
    report.write_text(run / "report.md", "\n".join(lines))
    return rows


@hydra.main(version_base="1.3", config_path="configs", config_name="evaluate")
def main(config: DictConfig) -> None:
    run = Path(HydraConfig.get().runtime.output_dir)
    try:
        if config.sweep:
            rows = compare(config, run)
            for row in rows:
                print(f"run {row['run']}: {row['overrides']}: {row['status']} "
                      f"test accuracy {row.get('test_accuracy')}")
            print(f"comparison: {run / 'comparison.md'}")
            return
        metrics = evaluate(config, run)
    except InputError as error:
        sys.exit(f"error: {error}")
    for name in ("test", "objects"):
        if name in metrics:
            print(f"{name}: accuracy {metrics[name]['accuracy']:.3f} over {metrics[name]['n']}")
    if "scenes" in metrics:
        s = metrics["scenes"]
        print(f"scenes: detection recall {s['detection_recall']:.3f} over {s['n_objects']} "
              f"objects, precision {s['precision']:.3f}, accuracy {s['accuracy']:.3f}")
    for problem in metrics["problems"]:
        print(f"not evaluated: {problem}")
    print(f"report: {run / 'report.md'}")


if __name__ == "__main__":
    main()
