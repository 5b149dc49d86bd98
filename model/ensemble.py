"""Ensembles of trained classifiers: one folder holding several checkpoints, read as one classifier
(model.inference.Classifier averages the members' probabilities, as the deep ensembles of
Lakshminarayanan et al. 2017 do).

    python -m model.ensemble OUT MEMBER [MEMBER ...] [--test-size N] [--replace]

copies each MEMBER (a checkpoint as `checkpoint=` names one: a run folder, an export, a path) into
OUT/member_<k> with its metrics.json, checks that the members read the same grids into the same
classes, scores the ensemble on the first member's recipe's test split, and writes OUT's
metrics.json and ensemble.json (model.checkpoint.ENSEMBLE_FILE). OUT is assembled beside itself
and renamed into place, so it is whole or absent; an OUT that exists is refused, or with
`--replace` replaced whole (its members may be among the MEMBERs: they are copied first). The
first member's recipe is the ensemble's: its test split, its validation split for a temperature
or a rejector.
"""

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from model.checkpoint import ENSEMBLE_FILE, is_ensemble, resolve
from model.inference import Classifier, versions
from model.metrics import score
from shapes import InputError
from shapes.atomic import replace_folder, write_json
from shapes.dataset import DatasetSpec, generate

METRICS = "metrics.json"


def member_metrics(folder: Path) -> dict | None:
    """The metrics.json a checkpoint folder (as `resolve` gives it) was exported or trained with,
    if any."""
    for path in (folder / METRICS, folder.parent.parent / METRICS):  # an export, a run's best
        if path.is_file():
            return json.loads(path.read_text())
    return None


def make_ensemble(out, members: list, test_size: int | None = None,
                  replace: bool = False) -> dict:
    """Make `out` an ensemble of the checkpoints `members` (see the module docstring); returns its
    metrics."""
    out = Path(out)
    if out.exists() and not replace:
        raise InputError(f"{out} exists: name a new folder for the ensemble, or replace it")
    if len(members) < 2:
        raise InputError(f"an ensemble needs at least two members, got {len(members)}")
    folders = [resolve(member) for member in members]
    for folder in folders:
        if is_ensemble(folder):
            raise InputError(f"{folder} is an ensemble: name its members instead")
    recorded = [member_metrics(folder) for folder in folders]
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        names = [f"member_{index}" for index in range(len(folders))]
        for name, folder, metrics in zip(names, folders, recorded, strict=True):
            shutil.copytree(folder, staging / name)
            if metrics is not None:
                write_json(staging / name / METRICS, metrics)
        (staging / ENSEMBLE_FILE).write_text(json.dumps({"members": names}))
        metrics = _scored(staging, test_size) | {
            "members": [{"source": str(member), "test_accuracy": (metrics or {})
                         .get("test_accuracy")} for member, metrics in zip(members, recorded,
                                                                             strict=True)]}
        write_json(staging / METRICS, metrics)
        replace_folder(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return metrics


def _scored(folder: Path, test_size: int | None) -> dict:
    """The ensemble's accuracy on its recipe's test split, each grid read once and over the
    symmetries."""
    classifier = Classifier(folder, rejector=None, symmetric=False)
    recipe = classifier.record["dataset"]
    size = test_size or recipe["splits"]["test"]
    split = generate(DatasetSpec.from_config(recipe | {"splits": {"test": size}}))["test"]
    once = score(classifier.grids(split.voxels), split.labels)
    classifier.symmetric = True  # the same members, read over the symmetries
    symmetric = score(classifier.grids(split.voxels), split.labels)
    return {"test_accuracy": once["accuracy"], "confusion": once["confusion"],
            "test_accuracy_symmetric": symmetric["accuracy"], "test_size": size,
            "classes": classifier.record["classes"], "versions": versions()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Make an ensemble of trained classifiers "
                                     "(model.ensemble's docstring).")
    parser.add_argument("out", help="the ensemble's folder (one that exists: with --replace)")
    parser.add_argument("members", nargs="+", help="checkpoints: run folders, exports, paths")
    parser.add_argument("--test-size", type=int, default=None,
                        help="test shapes to score it on (default: the first member's recipe's)")
    parser.add_argument("--replace", action="store_true", help="replace OUT if it exists")
    args = parser.parse_args(argv)
    try:
        if args.test_size is not None and args.test_size <= 0:
            raise InputError(f"--test-size must be positive, got {args.test_size}")
        metrics = make_ensemble(args.out, args.members, args.test_size, args.replace)
    except InputError as error:
        sys.exit(f"error: {error}")
    print(f"{args.out}: {len(args.members)} members, test accuracy {metrics['test_accuracy']:.4f} "
          f"read once, {metrics['test_accuracy_symmetric']:.4f} over the symmetries "
          f"({metrics['test_size']} shapes)")


if __name__ == "__main__":
    main()
