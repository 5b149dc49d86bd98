"""Hydra entry point: write a dataset of partial-view voxelized shapes.

    python -m shapes.generate out=DIR [seed=1] [splits.train=6000] [proportions=uniform] ...
    python -m shapes.generate out=DIR proportions=open_set [negatives=[torus,bowl]]
"""

import sys
import time
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig

from shapes import CLASSES, InputError, run_entry_point
from shapes.dataset import DatasetSpec, write_dataset


@hydra.main(version_base="1.3", config_path="../configs", config_name="generate")
def main(config: DictConfig) -> None:
    try:
        spec = DatasetSpec.from_config(config)
        started = time.perf_counter()
        splits = write_dataset(spec, config.out, config.format, config.workers,
                               progress=sys.stderr.isatty())
    except InputError as error:
        sys.exit(f"error: {error}")
    elapsed = time.perf_counter() - started
    total = sum(len(s.labels) for s in splits.values())
    print(f"wrote {total} shapes to {Path(config.out).resolve()} "
          f"in {elapsed:.1f} s (seed {spec.seed})")
    print(summary_table({name: s.labels for name, s in splits.items()}, spec.classes))


def summary_table(labels_by_split: dict, classes: tuple[str, ...] = CLASSES) -> str:
    """Counts per class (labels index `classes`) and split as an aligned text table."""
    header = ["split", *classes, "total"]
    rows = [[name, *np.bincount(labels, minlength=len(classes)).tolist(), len(labels)]
            for name, labels in labels_by_split.items()]
    widths = [max(len(str(row[i])) for row in [header, *rows]) for i in range(len(header))]
    return "\n".join("  ".join(str(v).rjust(w) if i else str(v).ljust(w)
                               for i, (v, w) in enumerate(zip(row, widths, strict=True)))
                     for row in [header, *rows])


if __name__ == "__main__":
    run_entry_point(main)
