"""The figures published from an evaluation: matching clusters to labelled objects, confusion,
precision/recall/F1 (calibration from model.metrics), and the summaries of objects and scenes.
"""

from dataclasses import dataclass

import numpy as np

from evaluation.labels import OTHER
from model.metrics import calibration, confusion_matrix
from pipeline.classify import UNKNOWN
from shapes import CLASSES


def iou_matrix(found: list[np.ndarray], truth: list[np.ndarray]) -> np.ndarray:
    """IoU of every (found, truth) pair of index sets."""
    out = np.zeros((len(found), len(truth)))
    for i, f in enumerate(found):
        for j, t in enumerate(truth):
            common = len(np.intersect1d(f, t, assume_unique=True))
            out[i, j] = common / (len(f) + len(t) - common) if common else 0.0
    return out


@dataclass(frozen=True)
class Matching:
    """found_of[j]: the cluster matched to truth j (-1: missed), one to one; iou[j]: truth j's
    best IoU with any cluster. over: missed truths split among several clusters (each holding
    >= 20 % of it); under: clusters holding >= 20 % of several truths."""

    found_of: np.ndarray
    iou: np.ndarray
    over: int
    under: int

    @property
    def recall(self) -> float:
        return float(np.mean(self.found_of >= 0)) if len(self.found_of) else float("nan")


def match(found: list[np.ndarray], truth: list[np.ndarray], threshold: float = 0.5) -> Matching:
    """Pair clusters with labelled objects, highest IoU first, each at most once."""
    ious = iou_matrix(found, truth)
    found_of = np.full(len(truth), -1)
    taken = np.zeros(len(found), bool)
    for i, j in zip(*np.unravel_index(np.argsort(-ious, axis=None), ious.shape), strict=True):
        if ious[i, j] < threshold:
            break
        if not taken[i] and found_of[j] < 0:
            found_of[j], taken[i] = i, True
    # Share of each truth that each cluster holds (none of an object the scan never saw).
    share = np.array([[len(np.intersect1d(f, t, assume_unique=True)) / max(len(t), 1)
                       for t in truth]
                      for f in found]).reshape(len(found), len(truth))
    holds = share >= 0.2
    over = int(sum(1 for j in range(len(truth)) if found_of[j] < 0 and holds[:, j].sum() > 1))
    under = int((holds.sum(axis=1) > 1).sum())
    best = ious.max(axis=0) if len(found) else np.zeros(len(truth))
    return Matching(found_of, best, over, under)


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for z = 1.96); (nan, nan) for no trials."""
    if trials == 0:
        return float("nan"), float("nan")
    rate = successes / trials
    centre = (rate + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * np.sqrt(rate * (1 - rate) / trials + z * z / (4 * trials * trials)) / (
        1 + z * z / trials)
    return float(centre - half), float(centre + half)


def confusion(true: list[str], predicted: list[str], labels=CLASSES) -> np.ndarray:
    """Counts: rows true, columns predicted, over `labels` (other labels ignored)."""
    index = {name: i for i, name in enumerate(labels)}
    return confusion_matrix([index.get(t, -1) for t in true], [index.get(p, -1) for p in predicted],
                            len(labels))


def per_class(matrix: np.ndarray, labels=CLASSES) -> dict:
    """Precision, recall, F1 and support per class from a confusion matrix."""
    out = {}
    for i, name in enumerate(labels):
        tp, predicted, support = matrix[i, i], matrix[:, i].sum(), matrix[i].sum()
        precision = tp / predicted if predicted else float("nan")
        recall = tp / support if support else float("nan")
        f1 = (2 * precision * recall / (precision + recall)
              if predicted and support and precision + recall > 0 else float("nan"))
        out[name] = {"precision": float(precision), "recall": float(recall), "f1": float(f1),
                     "n": int(support)}
    return out


def summary(true: list[str], predicted: list[str], probabilities: np.ndarray,
            classes=CLASSES) -> dict:
    """accuracy, n, per-class figures, confusion and calibration of predictions among `classes`
    (the four, or with `other` for a model trained with negatives; `unknown` counts as wrong)."""
    labels = np.array([classes.index(t) for t in true])
    matrix = confusion(true, predicted, classes)
    right = np.array(true) == np.array(predicted)
    return {"accuracy": float(right.mean()) if len(right) else float("nan"), "n": len(true),
            "classes": list(classes), "per_class": per_class(matrix, classes),
            "confusion": matrix.tolist(),
            "calibration": calibration(probabilities, labels) if len(true) else None}


def object_metrics(rows: list[dict]) -> dict:
    """summary() of the four classes' objects, how many went to recovery and the fraction
    predicted `unknown` (false_rejection); of the `other` objects, the same as `rejected`."""
    four = [r for r in rows if r["true"] != OTHER]
    others = [r for r in rows if r["true"] == OTHER]
    metrics = summary([r["true"] for r in four], [r["pred"] for r in four],
                      np.array([[r[c] for c in CLASSES] for r in four]).reshape(-1, len(CLASSES)))
    metrics["recovery"] = int(sum(r["recovery"] for r in four))
    metrics["false_rejection"] = _unknown_fraction(four)
    metrics["other"] = {"n": len(others), "recovery": int(sum(r["recovery"] for r in others)),
                        "rejected": _unknown_fraction(others),
                        "mean_confidence": float(np.mean([r["confidence"] for r in others]))
                        if others else float("nan")}
    return metrics


def _unknown_fraction(rows: list[dict]) -> float:
    return float(np.mean([r["pred"] == UNKNOWN for r in rows])) if rows else float("nan")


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


def grasp_metrics(object_rows: list[dict]) -> dict:
    """The grasps of a scene evaluation's labelled objects (rows with `grasp`, `proposed`, `pads`
    as evaluation.harness.grasp_columns makes them): the fraction of objects with an accepted
    grasp (a missed object has none), of the objects given a proposal (their best candidate),
    the fraction whose proposal passed the scan checks first time and the fraction left with an
    accepted grasp (a later candidate passed), why the others failed or why an object has no
    grasp, and what the accepted pads rested on."""
    proposed = [r for r in object_rows if r["proposed"]]
    accepted = [r for r in object_rows if r["grasp"] == "accepted"]
    return {"n_objects": len(object_rows),
            "accepted": len(accepted) / len(object_rows) if object_rows else float("nan"),
            "n_proposed": len(proposed),
            "proposed_passed": float(np.mean([r["proposed"] == "passed" for r in proposed]))
            if proposed else float("nan"),
            "proposed_accepted": float(np.mean([r["grasp"] == "accepted" for r in proposed]))
            if proposed else float("nan"),
            "proposed_failed": _counts(r["proposed"] for r in proposed
                                       if r["proposed"] != "passed"),
            "no_grasp": _counts(r["grasp"] for r in object_rows if r["grasp"] != "accepted"),
            "pads": _counts(r["pads"] for r in accepted),
            "tried_mean": float(np.mean([r["tried"] for r in accepted])) if accepted
            else float("nan")}


def _counts(values) -> dict:
    counts: dict = {}
    for value in values:
        counts[value] = counts.get(value, 0) + 1
    return dict(sorted(counts.items()))
