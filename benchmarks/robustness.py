"""Accuracy of a checkpoint under corruptions, as ModelNet-C and ImageNet-C measure it: the
checkpoint's recipe's test split re-rendered, each family of `shapes.corruptions` applied at
severities 1..5, the results voxelized with the classifier's settings (or the family's).

    python -m benchmarks.robustness checkpoint=default [size=300] [seed=0] [families=[rim,noise]]

Prints the accuracy table (a row per family, a column per severity, their mean and the family's
ECE of the probabilities as the classifier gives them, with the temperature stored with the
checkpoint) and writes it with the severity tables and the accuracy at the highest severity by
the object's size into the run folder's table.md, and everything, with the accuracy per class
and per size at every severity, into robustness.json. A checkpoint with an open-set rejector
beside it (`rejector.json`) also gets the fraction of the shapes it refuses, all of the four
classes, per family and severity (the table "Refused"). The last line is
`clean_accuracy=X mean_corruption_accuracy=Y`, Y the mean over families of the mean over
severities.
"""

import sys
import time
from itertools import pairwise
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from evaluation.robustness import score
from pipeline.classify import load_classifier
from shapes import InputError, run_entry_point
from shapes.atomic import atomic_path, write_json
from shapes.corruptions import SEVERITIES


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


def extent_table(results: dict) -> str:
    """Markdown: a row per family, its accuracy at the highest severity in each bin of the
    objects' largest extent (the bin's shapes counted in the header)."""
    edges = [f"{100 * edge:g}" for edge in results["extent_edges"]]
    names = [f"< {edges[0]} cm", *(f"{a}-{b} cm" for a, b in pairwise(edges)),
             f">= {edges[-1]} cm"]
    counts = results["clean"]["count_by_extent"]
    rows = ["| family | " + " | ".join(f"{name} ({n})" for name, n in zip(names, counts,
                                                                          strict=True)) + " |",
            "|---" * (len(names) + 1) + "|"]
    for name, figures in [("clean", results["clean"]), *results["families"].items()]:
        cells = ["" if np.isnan(a) else f"{a:.2f}" for a in figures["accuracy_by_extent"][-1]]
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def refusal_table(results: dict) -> str:
    """Markdown: a row per family, the fraction of shapes the rejector refused per severity and
    over all; clean first."""
    rows = ["| family | " + " | ".join(map(str, SEVERITIES)) + " | mean |",
            "|---" * (len(SEVERITIES) + 2) + "|",
            "| clean |" + " |" * len(SEVERITIES) + f" {results['clean']['mean_refused']:.3f} |"]
    for name, figures in results["families"].items():
        cells = [f"{r:.3f}" for r in figures["refused"]] + [f"{figures['mean_refused']:.3f}"]
        rows.append(f"| {name} | " + " | ".join(cells) + " |")
    rows.append("| **all corruptions** |" + " |" * len(SEVERITIES)
                + f" {results['corruptions']['mean_refused']:.3f} |")
    return "\n".join(rows)


def summary_line(results: dict) -> str:
    return (f"clean_accuracy={results['clean']['mean_accuracy']:.4f} "
            f"mean_corruption_accuracy={results['mean_corruption_accuracy']:.4f}")


@hydra.main(version_base="1.3", config_path="../configs", config_name="robustness")
def main(config: DictConfig) -> None:
    run = Path(HydraConfig.get().runtime.output_dir)
    started = time.perf_counter()
    try:
        classifier = load_classifier(config.checkpoint, symmetric=config.symmetric)
        results = score(classifier, config.size, config.seed, config.families)
    except InputError as error:
        sys.exit(f"error: {error}")
    results = {"checkpoint": str(config.checkpoint), "temperature": classifier.temperature,
               "wall_s": round(time.perf_counter() - started, 1), **results}
    table = accuracy_table(results)
    refused = ("" if "refused" not in results["clean"] else
               f"Refused by the open-set rejector ({classifier.rejector.score}; every shape is "
               f"of the four classes):\n\n{refusal_table(results)}\n\n")
    run.mkdir(parents=True, exist_ok=True)
    write_json(run / "robustness.json", results)
    with atomic_path(run / "table.md") as tmp:
        tmp.write_text(f"Accuracy of checkpoint={results['checkpoint']} on {results['size']} "
                       f"test shapes, corruption seed {results['seed']}, temperature "
                       f"{results['temperature']:.3f} ({results['wall_s']} s)\n\n{table}\n\n"
                       f"Severities:\n\n{severity_table(results)}\n\n"
                       f"At severity {SEVERITIES[-1]}, by the object's largest extent as seen "
                       f"(shapes per bin):\n\n{extent_table(results)}\n\n{refused}"
                       f"{summary_line(results)}\n")
    print(table)
    print(f"results: {run} ({results['wall_s']} s)")
    print(summary_line(results))


if __name__ == "__main__":
    run_entry_point(main)
