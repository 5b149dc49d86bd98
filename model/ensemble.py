"""Ensembles of trained classifiers: one folder holding several checkpoints, read as one classifier
(model.inference.Classifier averages the members' probabilities, as the deep ensembles of
Lakshminarayanan et al. 2017 do).

    python -m model.ensemble OUT MEMBER [MEMBER ...] [--gate CHECKPOINT] [--test-size N]
                             [--calibration-size N] [--replace]

copies each MEMBER (a checkpoint as `checkpoint=` names one: a run folder, an export, a path) into
OUT/member_<k> with its metrics.json, checks that the members read the same grids into the same
classes, scores the ensemble on the first member's recipe's test split, fits its temperature on
that recipe's validation split and writes OUT's metrics.json, ensemble.json
(model.checkpoint.ENSEMBLE_FILE) and calibration.json (model.checkpoint.CALIBRATION_FILE: the
mean of several nets' probabilities is less sure than each net, so the ensemble carries the
temperature that makes it as sure as it is right, and every reader applies it, the scene
pipeline's confidence loop included). OUT is assembled beside itself and renamed into place, so
it is whole or absent; an OUT that exists is refused, or with `--replace` replaced whole (its
members may be among the MEMBERs: they are copied first). The first member's recipe is the
ensemble's: its test split, its validation split for the temperature or a rejector.

`--gate`: a net trained with the negative class `other` (a recipe with `proportions.other`),
copied into OUT/gate. It names no class; its 1 - p(other) is the ensemble's open-set score
(model.openset's `not_other`), and OUT gets the rejector of that score at 5 % false rejection of
the recipe's validation split rendered clean (`--rejector-size` of its shapes, rejector.json), so
that every reader of the ensemble sends what the gate takes for none of the four to `unknown`.
Clean, not randomized as the recipe renders its validation split: real objects, once segmented,
fit their primitives as clean views do, not as the randomized ones (RMS residual median 0.39
voxels, clean 0.47, randomized 1.02); a threshold set on the randomized views refused 0.75 % of
the clean test where 5 % was asked and sent 2 of the 5 real bowls to `unknown` through the loop,
one set on clean views 3 of 5 (docs/open_set.md).
"""

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from model.checkpoint import CALIBRATION_FILE, ENSEMBLE_FILE, is_ensemble, resolve
from model.inference import Classifier, calibrate, versions
from model.metrics import score
from model.openset import fit_for_checkpoint
from shapes import InputError
from shapes.atomic import replace_folder, write_json
from shapes.dataset import DatasetSpec, generate

METRICS = "metrics.json"
CALIBRATION_SIZE = 800  # validation shapes, as evaluate.py fits its temperature on
GATE = "gate"
GATE_FALSE_REJECTION = 0.05
REJECTOR_SIZE = 400  # validation shapes, as python -m model.openset fits a threshold on


def member_metrics(folder: Path) -> dict | None:
    """The metrics.json a checkpoint folder (as `resolve` gives it) was exported or trained with,
    if any."""
    for path in (folder / METRICS, folder.parent.parent / METRICS):  # an export, a run's best
        if path.is_file():
            return json.loads(path.read_text())
    return None


def make_ensemble(out, members: list, test_size: int | None = None,
                  calibration_size: int = CALIBRATION_SIZE, replace: bool = False,
                  gate=None, rejector_size: int = REJECTOR_SIZE) -> dict:
    """Make `out` an ensemble of the checkpoints `members`, with a `gate` if one is given (see
    the module docstring); returns its metrics."""
    out = Path(out)
    if out.exists() and not replace:
        raise InputError(f"{out} exists: name a new folder for the ensemble, or replace it")
    if len(members) < 2:
        raise InputError(f"an ensemble needs at least two members, got {len(members)}")
    sources = [*members, *([] if gate is None else [gate])]
    folders = [resolve(source) for source in sources]
    for folder in folders:
        if is_ensemble(folder):
            raise InputError(f"{folder} is an ensemble: name its members instead")
    recorded = [member_metrics(folder) for folder in folders]
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        names = [f"member_{index}" for index in range(len(members))]
        names += [] if gate is None else [GATE]
        for name, folder, metrics in zip(names, folders, recorded, strict=True):
            shutil.copytree(folder, staging / name)
            if metrics is not None:
                write_json(staging / name / METRICS, metrics)
        listing = {"members": names[:len(members)]} | ({} if gate is None else {"gate": GATE})
        (staging / ENSEMBLE_FILE).write_text(json.dumps(listing))
        sourced = [{"source": str(source), "test_accuracy": (metrics or {}).get("test_accuracy")}
                   for source, metrics in zip(sources, recorded, strict=True)]
        metrics = _scored(staging, test_size, calibration_size) | {
            "members": sourced[:len(members)]}
        if gate is not None:
            rejector = fit_for_checkpoint(staging, "not_other", GATE_FALSE_REJECTION,
                                          rejector_size, clean=True)
            rejector.save(staging)
            metrics |= {"gate": sourced[-1], "rejector": rejector.to_record() | {
                "size": rejector_size}}
        write_json(staging / METRICS, metrics)
        write_json(staging / CALIBRATION_FILE, metrics["calibration"])
        replace_folder(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return metrics


def _scored(folder: Path, test_size: int | None, calibration_size: int) -> dict:
    """The ensemble's accuracy on its recipe's test split, each grid read once and over the
    symmetries, and its temperature (read over the symmetries, as every reader does)."""
    classifier = Classifier(folder, rejector=None, symmetric=False)
    recipe = classifier.record["dataset"]
    size = test_size or recipe["splits"]["test"]
    split = generate(DatasetSpec.from_config(recipe | {"splits": {"test": size}}))["test"]
    once = score(classifier.grids(split.voxels), split.labels)
    classifier.symmetric = True  # the same members, read over the symmetries
    symmetric = score(classifier.grids(split.voxels), split.labels)
    return {"test_accuracy": once["accuracy"], "confusion": once["confusion"],
            "test_accuracy_symmetric": symmetric["accuracy"], "test_size": size,
            "calibration": calibrate(classifier, calibration_size),
            "classes": classifier.record["classes"], "versions": versions()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Make an ensemble of trained classifiers "
                                     "(model.ensemble's docstring).")
    parser.add_argument("out", help="the ensemble's folder (one that exists: with --replace)")
    parser.add_argument("members", nargs="+", help="checkpoints: run folders, exports, paths")
    parser.add_argument("--gate", default=None,
                        help="a checkpoint trained with `other`: the ensemble's open-set score")
    parser.add_argument("--test-size", type=int, default=None,
                        help="test shapes to score it on (default: the first member's recipe's)")
    parser.add_argument("--calibration-size", type=int, default=CALIBRATION_SIZE,
                        help="validation shapes its temperature is fitted on (default: "
                        f"{CALIBRATION_SIZE})")
    parser.add_argument("--rejector-size", type=int, default=REJECTOR_SIZE,
                        help="validation shapes the gate's threshold is fitted on (default: "
                        f"{REJECTOR_SIZE})")
    parser.add_argument("--replace", action="store_true", help="replace OUT if it exists")
    args = parser.parse_args(argv)
    try:
        for flag, value in (("--test-size", args.test_size),
                            ("--calibration-size", args.calibration_size),
                            ("--rejector-size", args.rejector_size)):
            if value is not None and value <= 0:
                raise InputError(f"{flag} must be positive, got {value}")
        metrics = make_ensemble(args.out, args.members, args.test_size, args.calibration_size,
                                args.replace, args.gate, args.rejector_size)
    except InputError as error:
        sys.exit(f"error: {error}")
    print(f"{args.out}: {len(args.members)} members, test accuracy {metrics['test_accuracy']:.4f} "
          f"read once, {metrics['test_accuracy_symmetric']:.4f} over the symmetries "
          f"({metrics['test_size']} shapes), temperature "
          f"{metrics['calibration']['temperature']:.3f}"
          + ("" if args.gate is None else f", the gate's not_other threshold "
             f"{metrics['rejector']['threshold']:.4g}"))


if __name__ == "__main__":
    main()
