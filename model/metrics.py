"""Scores of class predictions: the confusion matrix, accuracy and loss, calibration error and
temperature scaling, and the matrix as text.

The one confusion matrix of the project (rows: true class, columns: predicted); training,
evaluation and the reports all take it from here.
"""

import numpy as np

from shapes import CLASSES


def confusion_matrix(true: np.ndarray, predicted: np.ndarray, n_classes: int) -> np.ndarray:
    """Counts of (true, predicted) label pairs; labels outside 0..n_classes-1 are left out."""
    true, predicted = np.asarray(true, int), np.asarray(predicted, int)
    known = (true >= 0) & (true < n_classes) & (predicted >= 0) & (predicted < n_classes)
    matrix = np.zeros((n_classes, n_classes), dtype=int)
    np.add.at(matrix, (true[known], predicted[known]), 1)
    return matrix


def score(probabilities: np.ndarray, labels: np.ndarray) -> dict:
    """Accuracy, mean cross-entropy and the confusion matrix of class probabilities."""
    predicted = probabilities.argmax(1)
    picked = probabilities[np.arange(len(labels)), labels]
    return {"accuracy": float((predicted == labels).mean()),
            "loss": float(-np.log(np.clip(picked, 1e-12, 1)).mean()),
            "confusion": confusion_matrix(labels, predicted, probabilities.shape[1]).tolist()}


def log_probabilities(probabilities) -> np.ndarray:
    """The logarithm of probabilities, a zero read as 1e-30 so that it stays finite."""
    return np.log(np.maximum(probabilities, 1e-30))


def calibration(probabilities: np.ndarray, labels: np.ndarray, bins: int = 10) -> dict:
    """Expected calibration error over equal-width confidence bins, and the bins (for a
    reliability diagram): lower edge, count, mean confidence, accuracy."""
    probabilities, labels = np.asarray(probabilities), np.asarray(labels)
    confidence = probabilities.max(axis=1)
    right = probabilities.argmax(axis=1) == labels
    which = np.minimum((confidence * bins).astype(int), bins - 1)
    table, ece = [], 0.0
    for b in range(bins):
        mine = which == b
        if mine.any():
            gap = abs(confidence[mine].mean() - right[mine].mean())
            ece += mine.mean() * gap
            table.append({"low": b / bins, "n": int(mine.sum()),
                          "confidence": float(confidence[mine].mean()),
                          "accuracy": float(right[mine].mean())})
    return {"ece": float(ece), "bins": table}


def fit_temperature(logits: np.ndarray, labels: np.ndarray) -> float:
    """The temperature T minimising the negative log-likelihood of softmax(logits / T)."""
    from scipy.optimize import minimize_scalar
    from scipy.special import log_softmax

    logits, labels = np.asarray(logits, float), np.asarray(labels)

    def nll(log_t):
        return -log_softmax(logits / np.exp(log_t), axis=1)[np.arange(len(labels)), labels].mean()

    return float(np.exp(minimize_scalar(nll, bounds=(-3, 3), method="bounded").x))


def confusion_table(confusion, classes=CLASSES) -> str:
    """The confusion matrix as aligned text, true classes down, predictions across."""
    width = max(len(c) for c in classes) + 2
    lines = ["true \\ predicted".ljust(width + 6) + "".join(c.rjust(width) for c in classes)]
    for name, row in zip(classes, confusion, strict=True):
        lines.append(name.ljust(width + 6) + "".join(str(v).rjust(width) for v in row))
    return "\n".join(lines)
