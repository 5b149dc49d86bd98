"""Open-set recognition of a checkpoint: the four classes told from shapes that are none of them.

    python -m benchmarks.open_set checkpoint=default [scores=[mahalanobis]] [families=[torus]]
        [real=../shared/real/manifest.csv]

For each score of model.openset, a rejector is fitted on the checkpoint's recipe (threshold at
`target` false rejection on its validation split) and measured on the four classes' shapes of its
test split (false rejection), on `per_family` shapes of each negative family of
shapes.kinds.NEGATIVES (AUROC, rejected at the threshold), and on the `other` objects of a real
manifest, each cut out and scored whole. A family is `held out` when the checkpoint's training
data had none of it (every family, for a model trained without `other`). Writes table.md and
open_set.json into the run folder; the last line is `heldout_auroc=X heldout_rejection=Y
false_rejection=Z` for the first score, over the held-out families.
"""

import sys
import time
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from model.inference import Classifier
from model.openset import LOGIT_SCORES, OTHER_INDEX, auroc, fit_for_checkpoint
from shapes import InputError
from shapes.atomic import atomic_path, write_json
from shapes.dataset import DatasetSpec, generate
from shapes.kinds import NEGATIVES, get_negative

NEGATIVE_SEED = 7919  # the negative shapes' streams, apart from the recipe's own seeds


def trained_families(record: dict) -> set[str]:
    """The negative families in a checkpoint's training data."""
    dataset = record["dataset"]
    if not dataset.get("proportions", {}).get("other"):
        return set()
    return set(dataset.get("negatives", NEGATIVES))


def default_scores(classifier: Classifier) -> list[str]:
    names = [name for name in LOGIT_SCORES if name != "not_other"]
    if len(classifier.record["classes"]) > OTHER_INDEX:
        names.insert(0, "not_other")
    return [*names, "mahalanobis"]


def measure(classifier: Classifier, checkpoint, scores, target: float, size: int,
            per_family: int, families, seed: int, real_grids: np.ndarray | None) -> dict:
    """Per score: its threshold, false rejection on the recipe's test split, AUROC and rejection
    of each family (and of the real `other` objects)."""
    families = list(NEGATIVES) if families is None else [get_negative(f).name for f in families]
    recipe = classifier.record["dataset"]
    test = generate(DatasetSpec.from_config(recipe | {"splits": {"test": size}}))["test"]
    known = test.voxels[test.labels < OTHER_INDEX]
    negatives = {}
    for number, family in enumerate(families):
        spec = DatasetSpec.from_config(recipe | {
            "seed": NEGATIVE_SEED + seed * len(NEGATIVES) + number, "splits": {"test": per_family},
            "proportions": {"other": 1}, "negatives": [family]})
        negatives[family] = generate(spec)["test"].voxels
    held_out = set(families) - trained_families(classifier.record)
    results = {}
    for name in scores:
        rejector = fit_for_checkpoint(checkpoint, name, target, size)
        in_scores = rejector.scores(*classifier.activations(known))
        row = {"threshold": rejector.threshold,
               "false_rejection": float(np.mean(~rejector.passes(in_scores))), "families": {}}
        for family, grids in negatives.items():
            out_scores = rejector.scores(*classifier.activations(grids))
            row["families"][family] = {
                "held_out": family in held_out, "auroc": auroc(in_scores, out_scores),
                "rejected": float(np.mean(~rejector.passes(out_scores)))}
        out = [f for f in row["families"].values() if f["held_out"]]
        row["heldout_auroc"] = float(np.mean([f["auroc"] for f in out])) if out else None
        row["heldout_rejection"] = float(np.mean([f["rejected"] for f in out])) if out else None
        if real_grids is not None and len(real_grids):
            real_scores = rejector.scores(*classifier.activations(real_grids))
            row["real_other"] = {"n": len(real_grids), "auroc": auroc(in_scores, real_scores),
                                 "rejected": float(np.mean(~rejector.passes(real_scores)))}
        results[name] = row
    return results


def real_other_grids(classifier: Classifier, manifest) -> np.ndarray:
    """The `other` objects of a manifest, cut out by their labels in their scene's "up" frame and
    voxelized with the classifier's settings."""
    from evaluation.harness import SceneCache
    from evaluation.labels import OTHER, read_manifest
    from pipeline.scene import PipelineSpec
    from shapes.voxelize import voxelize

    cache, grids = SceneCache(PipelineSpec()), []
    for item in read_manifest(manifest).objects:
        if item.kind == OTHER:
            grids.append(voxelize(cache.upright(item.cloud, item.labels), classifier.voxel))
    return np.stack(grids) if grids else np.zeros((0, *(classifier.voxel.size,) * 3), np.uint8)


def table(results: dict) -> str:
    """Markdown: a row per family (held out marked), AUROC and rejection per score."""
    names = list(results)
    header = "| family | held out | " + " | ".join(f"{n} AUROC | {n} rejected" for n in names)
    rows = [header + " |", "|---" * (2 + 2 * len(names)) + "|"]
    first = results[names[0]]
    for family, figures in first["families"].items():
        cells = [f"{results[n]['families'][family]['auroc']:.3f} | "
                 f"{results[n]['families'][family]['rejected']:.3f}" for n in names]
        rows.append(f"| {family} | {'yes' if figures['held_out'] else 'no'} | "
                    + " | ".join(cells) + " |")
    if "real_other" in first:
        rows.append(f"| real `other` ({first['real_other']['n']}) | yes | " + " | ".join(
            f"{results[n]['real_other']['auroc']:.3f} | {results[n]['real_other']['rejected']:.3f}"
            for n in names) + " |")
    rows.append("| false rejection (four classes) | | " + " | ".join(
        f" | {results[n]['false_rejection']:.3f}" for n in names) + " |")
    return "\n".join(rows)


def summary_line(results: dict) -> str:
    first = next(iter(results.values()))

    def fmt(value):
        return "none" if value is None else f"{value:.4f}"

    return (f"heldout_auroc={fmt(first['heldout_auroc'])} "
            f"heldout_rejection={fmt(first['heldout_rejection'])} "
            f"false_rejection={first['false_rejection']:.4f}")


@hydra.main(version_base="1.3", config_path="../configs", config_name="open_set")
def main(config: DictConfig) -> None:
    run = Path(HydraConfig.get().runtime.output_dir)
    started = time.perf_counter()
    try:
        for name in ("size", "per_family"):
            if not isinstance(config[name], int) or config[name] < 2:
                raise InputError(f"{name} must be an integer >= 2, got {config[name]!r}")
        classifier = Classifier(config.checkpoint, rejector=None)
        scores = (OmegaConf.to_object(config.scores) if config.scores is not None
                  else default_scores(classifier))
        real = real_other_grids(classifier, config.real) if config.real else None
        results = measure(classifier, config.checkpoint, scores, float(config.target),
                          config.size, config.per_family,
                          None if config.families is None else OmegaConf.to_object(
                              config.families), config.seed, real)
    except InputError as error:
        sys.exit(f"error: {error}")
    wall = round(time.perf_counter() - started, 1)
    run.mkdir(parents=True, exist_ok=True)
    write_json(run / "open_set.json", {"checkpoint": str(config.checkpoint), "wall_s": wall,
                                       "target": config.target, "scores": results})
    text = table(results)
    with atomic_path(run / "table.md") as tmp:
        tmp.write_text(f"Open-set figures of checkpoint={config.checkpoint} at "
                       f"{config.target:.0%} false rejection ({wall} s)\n\n{text}\n\n"
                       f"{summary_line(results)}\n")
    print(text)
    print(f"results: {run} ({wall} s)")
    print(summary_line(results))


if __name__ == "__main__":
    main()
