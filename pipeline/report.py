"""What an evaluation writes: CSV tables, Markdown tables and the report's figures.

Every file is written atomically (shapes.atomic), so an interrupted run leaves the previous
version or none.
"""

import csv
import io
import math

import numpy as np

from shapes import CLASSES
from shapes.atomic import atomic_path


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
    """Counts and row-normalised shares side by side."""
    plt = pyplot()
    matrix = np.asarray(matrix)
    totals = matrix.sum(axis=1, keepdims=True)
    shares = np.divide(matrix, totals, out=np.zeros(matrix.shape), where=totals > 0)
    figure, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    for ax, values, name, text in ((axes[0], matrix, "counts", "{:d}"),
                                   (axes[1], shares, "share of the row", "{:.2f}")):
        ax.imshow(values, cmap="Blues", vmin=0)
        for (i, j), value in np.ndenumerate(values):
            ax.text(j, i, text.format(value), ha="center", va="center",
                    color="white" if value > values.max() / 2 else "black")
        ax.set(xticks=range(len(labels)), yticks=range(len(labels)), xticklabels=labels,
               yticklabels=labels, xlabel="predicted", ylabel="true", title=f"{title}: {name}")
    save_figure(figure, path)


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


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only, no screen)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(figure, path, dpi: int = 90) -> None:
    """Write a figure as PNG atomically and close it."""
    figure.tight_layout()
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=dpi, format="png")
    pyplot().close(figure)


def _cell(value):
    if isinstance(value, float | np.floating):
        return "" if math.isnan(value) else f"{value:.4g}"
    return value
