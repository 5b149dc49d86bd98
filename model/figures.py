"""Figures: matplotlib on the Agg backend, atomic PNG files, and the confusion-matrix figure that
TensorBoard logs and evaluation reports share."""

import numpy as np

from shapes import CLASSES
from shapes.atomic import atomic_path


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


def confusion_figure(matrix, title: str, labels=CLASSES):
    """Counts and row-normalised shares side by side (the caller saves or logs and closes it)."""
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
    figure.tight_layout()
    return figure
