"""What an evaluation writes: CSV and Markdown tables, the report (`write_report`) and its figures.

Every file is written atomically (shapes.atomic), so an interrupted run leaves the previous
version or none.
"""

import csv
import io
import math
from pathlib import Path

import numpy as np

from model.figures import confusion_figure, pyplot, save_figure
from shapes import CLASSES
from shapes.atomic import atomic_path, write_json
from shapes.kinds import OTHER


def write_text(path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_csv(path, rows: list[dict], columns: list[str] | None = None) -> None:
    columns = columns or (list(rows[0]) if rows else [])
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: _cell(v) for k, v in row.items()} for row in rows)
    write_text(path, buffer.getvalue())


def markdown_table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(_cell(v)) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def confusion_markdown(matrix, labels=CLASSES) -> str:
    """Counts, each with its row's share."""
    matrix = np.asarray(matrix)
    totals = matrix.sum(axis=1, keepdims=True)
    shares = np.divide(matrix, totals, out=np.zeros(matrix.shape), where=totals > 0)
    rows = [[f"**{labels[i]}**", *(f"{c} ({s:.0%})" for c, s in zip(matrix[i], shares[i],
                                                                    strict=True)), totals[i, 0]]
            for i in range(len(labels))]
    return markdown_table(["true \\ predicted", *labels, "n"], rows)


def per_class_markdown(figures: dict) -> str:
    return markdown_table(["class", "precision", "recall", "F1", "n"],
                          [[name, f["precision"], f["recall"], f["f1"], f["n"]]
                           for name, f in figures.items()])


def plot_confusion(path, matrix, title: str, labels=CLASSES) -> None:
    """Counts and row-normalised shares side by side, as a PNG."""
    save_figure(confusion_figure(matrix, title, labels), path)


def plot_reliability(path, curves: dict[str, dict]) -> None:
    """Accuracy against confidence per bin, one curve per calibration result."""
    plt = pyplot()
    figure, ax = plt.subplots(figsize=(5, 5))
    ax.plot([0, 1], [0, 1], "k:", label="calibrated")
    for name, result in curves.items():
        bins = result["bins"]
        ax.plot([b["confidence"] for b in bins], [b["accuracy"] for b in bins], "o-",
                label=f"{name} (ECE {result['ece']:.3f})")
    ax.set(xlabel="confidence", ylabel="accuracy", xlim=(0, 1), ylim=(0, 1.02),
           title="Reliability")
    ax.legend(loc="upper left", fontsize=8)
    save_figure(figure, path)


def plot_objects(path, objects: list[tuple[str, np.ndarray]]) -> None:
    """Point clouds (in their "up" frame, z up) in perspective, each with its caption."""
    plt = pyplot()
    columns = min(3, len(objects))
    rows = math.ceil(len(objects) / columns)
    figure = plt.figure(figsize=(4 * columns, 4 * rows))
    for number, (caption, points) in enumerate(objects, start=1):
        ax = figure.add_subplot(rows, columns, number, projection="3d")
        ax.scatter(*points.T, s=1, c=points[:, 2], cmap="viridis")
        ax.set_box_aspect(np.ptp(points, axis=0) + 1e-6)
        ax.view_init(elev=25, azim=-60)
        ax.set_axis_off()
        ax.set_title(caption, fontsize=8)
    save_figure(figure, path)


def write_report(run: Path, config, metrics: dict, object_rows, scene_object_rows, scene_rows,
                 problems, wrong_pictures) -> None:
    with_other = any(OTHER in row for row in object_rows)
    classes = [*CLASSES, *([OTHER] if with_other else [])]
    columns = ["cloud", "labels", "true", "pred", "confidence", *classes, "iterations",
               "recovery", "rejected", "score", "n_points", "up", "note"]
    write_csv(run / "objects.csv", object_rows, columns)
    write_csv(run / "scenes.csv", scene_rows,
              ["scene", "objects", "clusters", "matched", "over", "under", "seconds"])
    write_csv(run / "scene_objects.csv", scene_object_rows,
              ["scene", "true", "n_points", "found", "iou", "pred", "confidence", "grasp",
               "proposed", "tried", "pads"])
    blocks = {name: metrics[name] for name in ("test", "objects") if name in metrics}
    confusion_rows = [{"set": name, "true": block["classes"][i],
                       **dict(zip(block["classes"], row, strict=True))}
                      for name, block in blocks.items()
                      for i, row in enumerate(block["confusion"])]
    write_csv(run / "confusion.csv", confusion_rows,
              ["set", "true", *max((b["classes"] for b in blocks.values()), key=len,
                                   default=CLASSES)])
    sections = {name: confusion_markdown(block["confusion"], block["classes"])
                for name, block in blocks.items()}
    write_text(run / "confusion.md", "".join(f"## {name}\n\n{table}\n"
                                            for name, table in sections.items()))
    confidences = markdown_table(
        ["object", "true", *classes, "decision"],
        [[f"{Path(r['cloud']).stem} {r['labels']}", r["true"], *(r[c] for c in classes),
          r["pred"]] for r in object_rows])
    write_text(run / "confidences.md", "# Confidences (as the thesis' Table 4.1)\n\n"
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
        plot_confusion(run / f"confusion_{name}.png", block["confusion"], name, block["classes"])
        curves[name] = block["calibration"]
        lines += [f"## {title}\n", f"Accuracy **{block['accuracy']:.3f}** over {block['n']}.\n",
                  sections[name], per_class_markdown(block["per_class"]),
                  f"![confusion](confusion_{name}.png)\n"]
    if "objects" in metrics:
        objects = metrics["objects"]
        other = objects["other"]
        lines.append(f"`other` objects (none of the four shapes): {other['n']}, sent to "
                     f"recovery {other['recovery']} (rejected: {other['rejected']:.0%}), mean "
                     f"confidence {other['mean_confidence']:.2f}; objects of the four shapes "
                     f"falsely rejected: {objects['false_rejection']:.0%}. Every object's "
                     "probabilities: [confidences.md](confidences.md).\n")
    if wrong_pictures:
        plot_objects(run / "wrong.png", wrong_pictures)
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
                  markdown_table(["scene", "objects", "clusters", "matched", "over",
                                         "under"],
                                        [[r[k] for k in ("scene", "objects", "clusters",
                                                         "matched", "over", "under")]
                                         for r in scene_rows])]
    curves = {k: v for k, v in curves.items() if v}
    if curves:
        plot_reliability(run / "reliability.png", curves)
        lines += ["## Calibration\n", "![reliability](reliability.png)\n"]
    if problems:
        lines += ["## Not evaluated\n", *(f"- {p}" for p in problems), ""]
    write_text(run / "report.md", "\n".join(lines))
    write_json(run / "metrics.json", metrics)


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, float | np.floating):
        return "" if math.isnan(value) else f"{value:.4g}"
    return value
