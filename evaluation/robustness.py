"""A classifier's accuracy and calibration under the corruption families of `shapes.corruptions`
(what `python -m benchmarks.robustness` prints and a study's comparison gives per run), and per
family its accuracy by the object's size: a corruption that costs small objects their shape
(a coarse fixed scale, a few points) shows there first. A classifier with an open-set rejector
also gets the fraction of the shapes its rejector refuses (all of them are of the four classes),
which the scene pipeline would send to recovery."""

import numpy as np

from evaluation.metrics import calibration
from shapes import CLASSES, InputError
from shapes.corruptions import FAMILIES, SEVERITIES, get_family, stream
from shapes.dataset import DatasetSpec, generate_sample
from shapes.voxelize import voxelize

EXTENT_EDGES = (0.08, 0.12, 0.16, 0.20)  # metres: bins of the object's largest extent as seen


def chosen_families(names=None, setting: str = "families") -> list:
    """The corruption families `names` names (one name, a list, or None: all); an empty list or
    an unknown name is an InputError naming the `setting` it came from."""
    names = list(FAMILIES) if names is None else [names] if isinstance(names, str) else list(
        names)
    if not names:
        raise InputError(f"{setting} is empty: name at least one (or null for all)")
    try:
        return [get_family(name) for name in names]
    except InputError as error:
        raise InputError(f"{setting}: {error}") from None


def score(classifier, size: int, seed: int, families=None) -> dict:
    """Accuracy and calibration of `classifier` on the four classes' shapes among `size` of its
    recipe's test split, clean and under each of `families` (names; None: all) at every
    severity."""
    chosen = chosen_families(families)
    if not isinstance(size, int) or size <= 0:
        raise InputError(f"size must be a positive integer, got {size!r}")
    if not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    spec = DatasetSpec.from_config(classifier.record["dataset"] | {"splits": {"test": size}})
    if spec.views != (1, 1):
        raise InputError(f"the corruptions need one-view shapes; the recipe has views {spec.views}")
    # The four classes' shapes only: a recipe with negatives also has `other` in its test split.
    samples = [sample for sample in (generate_sample(spec, "test", index) for index in range(size))
               if sample.label < len(CLASSES)]
    labels = np.array([sample.label for sample in samples])
    extent_bins = np.digitize([seen_extent(sample) for sample in samples], EXTENT_EDGES)
    clean = _read(classifier, np.stack([sample.voxels for sample in samples]))
    results = {"size": size, "seed": seed, "extent_edges": list(EXTENT_EDGES),
               "clean": _figures([clean], labels, extent_bins), "families": {}}
    everything = []
    for family in chosen:
        readings = []
        for severity in SEVERITIES:
            voxel = family.voxel(classifier.voxel, severity)
            grids = [voxelize(family(sample, severity, stream(seed, family.name, index), spec),
                              voxel) for index, sample in enumerate(samples)]
            readings.append(_read(classifier, np.stack(grids)))
        results["families"][family.name] = {"unit": family.unit, "levels": list(family.levels),
                                            **_figures(readings, labels, extent_bins)}
        everything += readings
    results["corruptions"] = _figures(everything, labels, extent_bins)
    results["mean_corruption_accuracy"] = float(np.mean(
        [figures["mean_accuracy"] for figures in results["families"].values()]))
    return results


def seen_extent(sample) -> float:
    """The largest extent (m) of the object's points in a rendered sample (0 for none seen)."""
    points = sample.points[~sample.on_floor]
    return float(np.ptp(points, axis=0).max()) if len(points) else 0.0


def _read(classifier, grids: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """The classifier's probabilities of grids, and which of them its rejector refuses (None
    without a rejector)."""
    if getattr(classifier, "rejector", None) is None:
        return classifier.grids(grids), None
    assessment = classifier.assess(grids)
    return assessment.probabilities, ~assessment.accepted


def _figures(readings: list[tuple], labels: np.ndarray, extent_bins: np.ndarray) -> dict:
    """Accuracy of each of the `readings` (one (probabilities, refused) per severity), and per
    severity in each bin of the objects' extent (`extent_bins`: the bin of each shape; NaN for an
    empty bin); over all of them, its mean, ECE and accuracy per class; with a rejector, the
    fraction it refused at each severity and over all."""
    probabilities, refused = zip(*readings, strict=True)
    right = [p.argmax(axis=1) == labels for p in probabilities]
    pooled, repeated = np.concatenate(right), np.tile(labels, len(right))
    bins = range(len(EXTENT_EDGES) + 1)
    rejection = {} if refused[0] is None else {
        "refused": [float(r.mean()) for r in refused],
        "mean_refused": float(np.concatenate(refused).mean())}
    return rejection | {"accuracy": [float(r.mean()) for r in right],
            "accuracy_by_extent": [[float(r[extent_bins == b].mean()) if (extent_bins == b).any()
                                    else float("nan") for b in bins] for r in right],
            "count_by_extent": [int((extent_bins == b).sum()) for b in bins],
            "mean_accuracy": float(pooled.mean()),
            "ece": calibration(np.concatenate(probabilities), repeated)["ece"],
            "per_class": {name: float(pooled[repeated == k].mean()) if (repeated == k).any()
                          else float("nan") for k, name in enumerate(CLASSES)}}
