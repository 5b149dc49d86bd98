"""Accuracy of a checkpoint under corruptions, as ModelNet-C and ImageNet-C measure it: the
checkpoint's recipe's test split re-rendered, each family of `shapes.corruptions` applied at
severities 1..5, the results voxelized with the classifier's settings (or the family's).

    python -m benchmarks.robustness checkpoint=default [size=300] [seed=0] [families=[rim,noise]]

Prints the accuracy table (a row per family, a column per severity, their mean and the family's
ECE) and writes it with the severity tables into the run folder's table.md, and everything, with
the accuracy per class, into robustness.json. The last line is
`clean_accuracy=X mean_corruption_accuracy=Y`, Y the mean over families of the mean over
severities.
"""

import sys
import time
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from evaluation.metrics import calibration
from pipeline.classify import load_classifier
from shapes import CLASSES, InputError
from shapes.atomic import atomic_path, write_json
from shapes.corruptions import FAMILIES, SEVERITIES, get_family, stream
from shapes.dataset import DatasetSpec, generate_sample
from shapes.voxelize import voxelize


def score(classifier, size: int, seed: int, families=None) -> dict:
    """Accuracy and calibration of `classifier` on the four classes' shapes among `size` of its
    recipe's test split, clean and under each of `families` (names; None: all) at every
    severity."""
    names = list(FAMILIES) if families is None else [families] if isinstance(
        families, str) else list(families)
    if not names:
        raise InputError("families is empty: name at least one (or null for all)")
    chosen = [get_family(name) for name in names]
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
    clean = classifier.grids(np.stack([sample.voxels for sample in samples]))
    results = {"size": size, "seed": seed, "clean": _figures([clean], labels), "families": {}}
    everything = []
    for family in chosen:
        probabilities = []
        for severity in SEVERITIES:
            voxel = family.voxel(classifier.voxel, severity)
            grids = [voxelize(family(sample, severity, stream(seed, family.name, index), spec),
                              voxel) for index, sample in enumerate(samples)]
            probabilities.append(classifier.grids(np.stack(grids)))
        results["families"][family.name] = {"unit": family.unit, "levels": list(family.levels),
                                            **_figures(probabilities, labels)}
        everything += probabilities
    results["corruptions"] = _figures(everything, labels)
    results["mean_corruption_accuracy"] = float(np.mean(
        [figures["mean_accuracy"] for figures in results["families"].values()]))
    return results


def _figures(probabilities: list[np.ndarray], labels: np.ndarray) -> dict:
    """Accuracy of each of the `probabilities` (one array per severity) and, over all of them,
    its mean, ECE and accuracy per class."""
    right = [p.argmax(axis=1) == labels for p in probabilities]
    pooled, repeated = np.concatenate(right), np.tile(labels, len(right))
    return {"accuracy": [float(r.mean()) for r in right],
            "mean_accuracy": float(pooled.mean()),
            "ece": calibration(np.concatenate(probabilities), repeated)["ece"],
            "per_class": {name: float(pooled[repeated == k].mean()) if (repeated == k).any()
                          else float("nan") for k, name in enumerate(CLASSES)}}


def accuracy_table(results: dict) -> str:
    """Markdown: a row per family, accuracy per severity, its mean and ECE; clean first."""
    clean = results["clean"]
    rows = ["| family | " + " | ".join(map(str, SEVERITIES)) + " | mean | ECE |",
            "|---" * (len(SEVERITIES) + 3) + "|",
            "| clean |" + " |" * len(SEVERITIES)
            + f" {clean['mean_accuracy']:.3f} | {clean['ece']:.3f} |"]
    for name, figures in results["families"].items():
        cells = [f"{a:.3f}" for a in figures["accuracy"]]
        cells += [f"{figures['mean_accuracy']:.3f}", f"{figures['ece']:.3f}"]
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    suite = results["corruptions"]
    rows.append("| **all corruptions** |" + " |" * len(SEVERITIES)
                + f" {results['mean_corruption_accuracy']:.3f} | {suite['ece']:.3f} |")
    return "\n".join(rows)


def severity_table(results: dict) -> str:
    """Markdown: each family's level at every severity."""
    rows = ["| family | unit | " + " | ".join(map(str, SEVERITIES)) + " |",
            "|---" * (len(SEVERITIES) + 2) + "|"]
    for name, figures in results["families"].items():
        rows.append(f"| {name} | {figures['unit']} | "
                    + " | ".join(f"{level:g}" for level in figures["levels"]) + " |")
    return "\n".join(rows)


def summary_line(results: dict) -> str:
    return (f"clean_accuracy={results['clean']['mean_accuracy']:.4f} "
            f"mean_corruption_accuracy={results['mean_corruption_accuracy']:.4f}")


@hydra.main(version_base="1.3", config_path="../configs", config_name="robustness")
def main(config: DictConfig) -> None:
    run = Path(HydraConfig.get().runtime.output_dir)
    started = time.perf_counter()
    try:
        classifier = load_classifier(config.checkpoint)
        results = score(classifier, config.size, config.seed, config.families)
    except InputError as error:
        sys.exit(f"error: {error}")
    results = {"checkpoint": str(config.checkpoint),
               "wall_s": round(time.perf_counter() - started, 1), **results}
    table = accuracy_table(results)
    run.mkdir(parents=True, exist_ok=True)
    write_json(run / "robustness.json", results)
    with atomic_path(run / "table.md") as tmp:
        tmp.write_text(f"Accuracy of checkpoint={results['checkpoint']} on {results['size']} "
                       f"test shapes, corruption seed {results['seed']} "
                       f"({results['wall_s']} s)\n\n{table}\n\nSeverities:\n\n"
                       f"{severity_table(results)}\n\n{summary_line(results)}\n")
    print(table)
    print(f"results: {run} ({results['wall_s']} s)")
    print(summary_line(results))


if __name__ == "__main__":
    main()
