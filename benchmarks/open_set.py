"""Open-set recognition of a checkpoint: the four classes told from shapes that are none of them.

    python -m benchmarks.open_set checkpoint=default [scores=[mahalanobis]] [families=[torus]]
        [real=../shared/real/manifest.csv]

For each score of model.openset, a rejector is fitted on the checkpoint's recipe (threshold at
`target` false rejection on its validation split, rendered clean where `clean`, as the shipped
rejector's is) and measured on the four classes' shapes of its test split (false rejection), on
`per_family` shapes of each negative family of shapes.kinds.NEGATIVES (AUROC, rejected at the
threshold), and on the `other` objects of a real manifest, each cut out and scored whole; and each
family's rejection at the threshold that rejects `target` of the test split's four classes (the
ROC's point, as "rejected at 5 % false rejection" is read in the open-set literature). A family is
`held out` when the checkpoint's training data had none of it (every family, for a model trained
without `other`). Writes table.md and open_set.json into the run folder; the last line is
`heldout_auroc=X heldout_rejection=Y false_rejection=Z heldout_rejection_at_target=W` for the first
score, over the held-out families.
"""

import sys
import time
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from evaluation.open_set import default_scores, measure, real_other_grids
from model.inference import Classifier
from model.openset import strict_fraction
from pipeline import checks
from shapes import InputError, run_entry_point
from shapes.atomic import atomic_path, write_json


def table(results: dict, target: float) -> str:
    """Markdown: a row per family (held out marked); per score its AUROC, the fraction rejected at
    the fitted threshold and at the test's `target` false rejection."""
    names = list(results)
    header = "| family | held out | " + " | ".join(
        f"{n} AUROC | {n} rejected | {n} at {target:.0%}" for n in names)
    rows = [header + " |", "|---" * (2 + 3 * len(names)) + "|"]

    def cells(figures: dict) -> str:
        return (f"{figures['auroc']:.3f} | {figures['rejected']:.3f} | "
                f"{figures['rejected_at_target']:.3f}")

    first = results[names[0]]
    for family, figures in first["families"].items():
        rows.append(f"| {family} | {'yes' if figures['held_out'] else 'no'} | "
                    + " | ".join(cells(results[n]["families"][family]) for n in names) + " |")
    if "real_other" in first:
        rows.append(f"| real `other` ({first['real_other']['n']}) | yes | "
                    + " | ".join(cells(results[n]["real_other"]) for n in names) + " |")
    rows.append("| false rejection (four classes) | | " + " | ".join(
        f" | {results[n]['false_rejection']:.3f} | {target:.3f}" for n in names) + " |")
    return "\n".join(rows)


def summary_line(results: dict) -> str:
    first = next(iter(results.values()))

    def fmt(value):
        return "none" if value is None else f"{value:.4f}"

    return (f"heldout_auroc={fmt(first['heldout_auroc'])} "
            f"heldout_rejection={fmt(first['heldout_rejection'])} "
            f"false_rejection={first['false_rejection']:.4f} "
            f"heldout_rejection_at_target={fmt(first['heldout_rejection_at_target'])}")


@hydra.main(version_base="1.3", config_path="../configs", config_name="open_set")
def main(config: DictConfig) -> None:
    run = Path(HydraConfig.get().runtime.output_dir)
    started = time.perf_counter()
    try:
        for name in ("size", "per_family"):
            if not isinstance(config[name], int) or config[name] < 2:
                raise InputError(f"{name} must be an integer >= 2, got {config[name]!r}")
        checks.count("seed", config.seed, least=0)
        checks.number("target", config.target)
        strict_fraction("target", config.target)
        checks.flag("clean", config.clean)
        classifier = Classifier(config.checkpoint, rejector=None, symmetric=config.symmetric)
        scores = (OmegaConf.to_object(config.scores) if config.scores is not None
                  else default_scores(classifier))
        for name in scores:  # before any shape is made
            classifier.check_score(name)
        real = real_other_grids(classifier, config.real) if config.real else None
        results = measure(classifier, config.checkpoint, scores, float(config.target),
                          config.size, config.per_family,
                          None if config.families is None else OmegaConf.to_object(
                              config.families), config.seed, real, config.clean)
    except InputError as error:
        sys.exit(f"error: {error}")
    wall = round(time.perf_counter() - started, 1)
    run.mkdir(parents=True, exist_ok=True)
    write_json(run / "open_set.json", {"checkpoint": str(config.checkpoint), "wall_s": wall,
                                       "target": config.target, "scores": results})
    text = table(results, config.target)
    with atomic_path(run / "table.md") as tmp:
        tmp.write_text(f"Open-set figures of checkpoint={config.checkpoint} at "
                       f"{config.target:.0%} false rejection ({wall} s)\n\n{text}\n\n"
                       f"{summary_line(results)}\n")
    print(text)
    print(f"results: {run} ({wall} s)")
    print(summary_line(results))


if __name__ == "__main__":
    run_entry_point(main)
