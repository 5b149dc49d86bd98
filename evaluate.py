"""Hydra entry point: evaluation of a trained classifier and of the scene pipeline.

    python evaluate.py                                   # shipped model, generated data
    python evaluate.py real=../shared/real/manifest.csv  # real objects and scenes
    python evaluate.py test=data/thesis/test.npz checkpoint=outputs/train/RUN
    python evaluate.py sweep=multirun/train/DATE [real=MANIFEST]   # compare a sweep's runs
    python evaluate.py sweep=DIR earlier=docs/results/NAME/comparison.csv  # and keep those rows

The work is done by the `evaluation` package. Writes metrics.json, objects.csv, scenes.csv,
confusion.csv/.md, confidences.md, report.md and its figures into the run folder
(configs/evaluate.yaml); for a sweep, comparison.csv/.md, one figure per swept key and report.md.
"""

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from evaluation.comparison import compare
from evaluation.harness import evaluate
from shapes import InputError, run_entry_point


@hydra.main(version_base="1.3", config_path="configs", config_name="evaluate")
def main(config: DictConfig) -> None:
    run = Path(HydraConfig.get().runtime.output_dir)
    try:
        if config.sweep:
            rows = compare(config, run)
            for row in rows:
                print(f"run {row['run']}: {row['overrides']}: {row['status']} "
                      f"test accuracy {row.get('test_accuracy')}")
            print(f"comparison: {run / 'comparison.md'}")
            return
        metrics = evaluate(config, run)
    except InputError as error:
        sys.exit(f"error: {error}")
    for name in ("test", "objects"):
        if name in metrics:
            print(f"{name}: accuracy {metrics[name]['accuracy']:.3f} over {metrics[name]['n']}")
    if "scenes" in metrics:
        s = metrics["scenes"]
        print(f"scenes: detection recall {s['detection_recall']:.3f} over {s['n_objects']} "
              f"objects, precision {s['precision']:.3f}, accuracy {s['accuracy']:.3f}")
    for problem in metrics["problems"]:
        print(f"not evaluated: {problem}")
    print(f"report: {run / 'report.md'}")


if __name__ == "__main__":
    run_entry_point(main)
