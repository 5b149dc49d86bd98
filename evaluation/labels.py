"""Labelled objects: manifests, the objects' points in their clouds, and "up" without a plane.

A manifest (the format of `../shared/real/README.md`: `cloud,labels,class,note`) names labelled
objects: the points of a cloud whose per-point `label` lies in LO..HI, or `all` of its points.
"""

import csv
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from shapes import CLASSES, InputError
from shapes.kinds import OTHER

LABELS = (*CLASSES, OTHER)


@dataclass(frozen=True)
class LabelledObject:
    """One manifest row: `labels` None means every point of the cloud."""

    cloud: Path
    labels: tuple[int, int] | None
    kind: str
    note: str = ""

    @property
    def labels_text(self) -> str:
        return "all" if self.labels is None else f"{self.labels[0]}-{self.labels[1]}"


def parse_labels(text: str) -> tuple[int, int] | None:
    """`all` -> None; `LO-HI` -> (LO, HI) with 0 <= LO <= HI."""
    text = text.strip()
    if text == "all":
        return None
    low, sep, high = text.partition("-")
    if not sep or not low.isdigit() or not high.isdigit() or int(low) > int(high):
        raise InputError(f"labels must be 'all' or LO-HI with LO <= HI, got {text!r}")
    return int(low), int(high)


@dataclass(frozen=True)
class Manifest:
    """A manifest's good rows, one message per bad row, and the clouds that a bad row names: their
    labelled objects are incomplete, so they are no scene to score detection on."""

    objects: list[LabelledObject]
    problems: list[str]
    incomplete: frozenset[Path]


def read_manifest(path) -> Manifest:
    """The manifest's objects (cloud paths relative to its folder) and its bad rows."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"manifest {path} does not exist")
    with open(path, newline="") as file:
        reader = csv.DictReader(file)
        missing = {"cloud", "labels", "class"} - set(reader.fieldnames or ())
        if missing:
            raise InputError(f"{path}: no column {', '.join(sorted(missing))} "
                             "(expected cloud,labels,class,note)")
        objects, problems, incomplete = [], [], set()
        for line, row in enumerate(reader, start=2):
            cloud = (row["cloud"] or "").strip()
            try:
                if not cloud:
                    raise InputError("empty cloud")
                kind = (row["class"] or "").strip()
                if kind not in LABELS:
                    raise InputError(f"unknown class {kind!r} (known: {', '.join(LABELS)})")
                objects.append(LabelledObject(path.parent / cloud,
                                              parse_labels(row["labels"] or ""), kind,
                                              (row.get("note") or "").strip()))
            except InputError as error:
                problems.append(f"{path}:{line}: {error}")
                if cloud:
                    incomplete.add(path.parent / cloud)
    return Manifest(objects, problems, frozenset(incomplete))


def write_manifest(path, objects: list[LabelledObject]) -> None:
    """The objects as a manifest at `path` (written whole or not at all), each cloud's path
    relative to its folder."""
    from shapes.atomic import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as file:
        writer = csv.DictWriter(file, ["cloud", "labels", "class", "note"])
        writer.writeheader()
        writer.writerows({"cloud": str(item.cloud.relative_to(path.parent)),
                          "labels": item.labels_text, "class": item.kind, "note": item.note}
                         for item in objects)


def derive_manifest(path, out, write_cloud, suffix: str | None = None) -> Path:
    """The manifest at `path` copied into the folder `out` with each of its clouds replaced by
    `write_cloud(source, target)`'s (called once per cloud, its message printed; `suffix`
    replaces the clouds' own); a cloud it refuses with an InputError is skipped, with its rows.
    The targets keep the clouds' paths below the manifest's folder, or below the folder they
    share where some lie outside it, so that none is written outside `out`. Returns the new
    manifest's path; InputError where no row is left."""
    path, out = Path(path), Path(out)
    objects = [replace(item, cloud=Path(os.path.abspath(item.cloud)))  # no '..' left
               for item in read_manifest(path).objects]
    root = Path(os.path.abspath(path.parent))
    if not all(item.cloud.is_relative_to(root) for item in objects):  # absolute paths elsewhere
        root = Path(os.path.commonpath([item.cloud.parent for item in objects]))
    rows, written, skipped = [], set(), set()
    for item in objects:
        relative = item.cloud.relative_to(root)
        target = out / (relative.with_suffix(suffix) if suffix else relative)
        if item.cloud not in written | skipped:
            try:
                print(f"{relative}: {write_cloud(item.cloud, target)}")
                written.add(item.cloud)
            except InputError as error:
                print(f"skipped: {error}")
                skipped.add(item.cloud)
        if item.cloud in written:
            rows.append(replace(item, cloud=target))
    if not rows:
        raise InputError(f"{path}: no cloud left to write")
    write_manifest(out / "manifest.csv", rows)
    return out / "manifest.csv"


def object_points(cloud, labels: tuple[int, int] | None) -> np.ndarray:
    """Indices of the cloud's points that make the object."""
    if labels is None:
        return np.arange(len(cloud))
    if "label" not in cloud.fields:
        raise InputError(f"{cloud.source}: no per-point 'label' field for labels "
                         f"{labels[0]}-{labels[1]}")
    label = cloud.fields["label"]
    index = np.flatnonzero((label >= labels[0]) & (label <= labels[1]))
    if len(index) == 0:
        raise InputError(f"{cloud.source}: no point has a label in {labels[0]}-{labels[1]}")
    return index
