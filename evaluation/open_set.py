"""How well a classifier tells the four classes from shapes that are none of them: per score of
`model.openset`, a rejector fitted on the checkpoint's recipe and measured on its test split, on
the negative families of `shapes.kinds.NEGATIVES` and on real `other` objects (what
`python -m benchmarks.open_set` prints and a study's comparison gives per run). A family that the
checkpoint's recipe (or its gate's) draws as one of the four classes (`DatasetSpec.variants`) is
one of them for it, not a negative, and is not measured."""

import numpy as np

from evaluation.harness import SceneCache
from evaluation.labels import OTHER, read_manifest
from model.inference import Classifier
from model.openset import (
    OTHER_INDEX,
    SCORES,
    auroc,
    fit_rejectors,
    reads_residuals,
    rejection_at,
)
from pipeline.scene import PipelineSpec
from shapes import InputError
from shapes.dataset import DatasetSpec, generate
from shapes.kinds import NEGATIVES, get_negative
from shapes.voxelize import voxelize

NEGATIVE_SEED = 7919  # the negative shapes' streams, apart from the recipe's own seeds


def trained_families(record: dict) -> set[str]:
    """The negative families in a checkpoint's training data (its gate's, where it has one)."""
    dataset = record.get("gate", record)["dataset"]
    if not dataset.get("proportions", {}).get("other"):
        return set()
    return set(dataset.get("negatives", NEGATIVES))


def variant_families(record: dict) -> set[str]:
    """The negative families a checkpoint's recipe or its gate's draws as one of the four."""
    return {family for source in (record, record.get("gate", {}))
            for shares in (source.get("dataset", {}).get("variants") or {}).values()
            for family in shares}


def default_scores(classifier: Classifier) -> list[str]:
    """Every score the classifier can give (Classifier.score_refusal), not_other first."""
    order = ["not_other", *(name for name in SCORES if name != "not_other")]
    return [name for name in order if classifier.score_refusal(name) is None]


def measure(classifier: Classifier, checkpoint, scores, target: float, size: int,
            per_family: int, families, seed: int, real_grids: np.ndarray | None,
            clean: bool = False) -> dict:
    """Per score: its threshold, false rejection on the recipe's test split, AUROC and rejection
    of each family (and of the real `other` objects): at the threshold fitted on the validation
    split (`rejected`; rendered clean where `clean`, model.openset.fit_rejectors) and at the
    one that rejects `target` of the test split's four classes (`rejected_at_target`, the ROC's
    point)."""
    variants = variant_families(classifier.record)
    families = ([f for f in NEGATIVES if f not in variants] if families is None
                else [get_negative(f).name for f in families])
    drawn_as_class = sorted(variants & set(families))
    if drawn_as_class:
        raise InputError(f"families={drawn_as_class[0]}: this checkpoint's recipe draws it as "
                         "one of the four classes (variants), not as a negative")
    recipe = classifier.record["dataset"]
    test = generate(DatasetSpec.from_config(recipe | {"splits": {"test": size}}))["test"]
    held_out = set(families) - trained_families(classifier.record)
    residuals = any(map(reads_residuals, scores))  # fitted once for every score

    def activations(grids):
        return classifier.activations(grids, residuals=residuals)

    known = activations(test.voxels[test.labels < OTHER_INDEX])
    negatives = {family: activations(negative_grids(recipe, family, per_family, seed))
                 for family in families}
    real = None if real_grids is None or not len(real_grids) else activations(real_grids)
    results = {}
    rejectors = fit_rejectors(checkpoint, scores, target, size, classifier.symmetric, clean)
    for name, rejector in rejectors.items():
        in_scores = rejector.scores(*known)
        row = {"threshold": rejector.threshold,
               "false_rejection": float(np.mean(~rejector.passes(in_scores))), "families": {}}
        for family, grids in negatives.items():
            out_scores = rejector.scores(*grids)
            row["families"][family] = {
                "held_out": family in held_out, "auroc": auroc(in_scores, out_scores),
                "rejected": float(np.mean(~rejector.passes(out_scores))),
                "rejected_at_target": rejection_at(in_scores, out_scores, target)}
        out = [f for f in row["families"].values() if f["held_out"]]
        for key, figure in (("heldout_auroc", "auroc"), ("heldout_rejection", "rejected"),
                            ("heldout_rejection_at_target", "rejected_at_target")):
            row[key] = float(np.mean([f[figure] for f in out])) if out else None
        if real is not None:
            real_scores = rejector.scores(*real)
            row["real_other"] = {"n": len(real_grids), "auroc": auroc(in_scores, real_scores),
                                 "rejected": float(np.mean(~rejector.passes(real_scores))),
                                 "rejected_at_target": rejection_at(in_scores, real_scores,
                                                                    target)}
        results[name] = row
    return results


def negative_grids(recipe: dict, family: str, count: int, seed: int) -> np.ndarray:
    """`count` shapes of a negative family, generated and voxelized as `recipe` does, from a
    stream of their own: the same whichever other families are measured beside them."""
    spec = DatasetSpec.from_config(recipe | {
        "seed": NEGATIVE_SEED + seed * len(NEGATIVES) + list(NEGATIVES).index(family),
        "splits": {"test": count}, "proportions": {"other": 1}, "negatives": [family]})
    return generate(spec)["test"].voxels


def real_other_grids(classifier: Classifier, manifest) -> np.ndarray:
    """The `other` objects of a manifest, cut out by their labels in their scene's "up" frame and
    voxelized with the classifier's settings."""
    cache, grids = SceneCache(PipelineSpec()), []
    for item in read_manifest(manifest).objects:
        if item.kind == OTHER:
            grids.append(voxelize(cache.upright(item.cloud, item.labels), classifier.voxel))
    return np.stack(grids) if grids else np.zeros((0, *(classifier.voxel.size,) * 3), np.uint8)
