"""Datasets of partial-view voxelized shapes: sampling, parallel rendering, files on disk.

Shapes are the four primitive classes (labels 0-3) and, where the proportions give `other` a
weight, shapes of negative families labelled `other` (label 4). Without `other` a dataset is what
it was before negatives existed, byte for byte. A recipe may also draw a share of a class from a
negative family (`variants`): what counts as that class is a labelling convention, and real
scans label an open-topped pot or mug a cylinder, which the `cup` family makes.

Sample i of a split depends only on (seed, split, i): it can be rendered alone, and a dataset is
byte-identical whatever the number of worker processes. A dataset folder holds `{split}.npz`
(voxels, labels, classes: the class names the labels index), optionally `{split}_points.npz` (the
points before voxelization), and `dataset.yaml`, written last: a folder without it is incomplete.
"""

import contextlib
import dataclasses
import functools
import hashlib
import os
import platform
import time
from collections.abc import Iterator, Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from importlib import metadata
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import yaml

from shapes import InputError
from shapes.atomic import atomic_path
from shapes.kinds import DEFAULT_NEGATIVES, NEGATIVES, OPEN_SET_CLASSES, OTHER, get_negative
from shapes.primitives import PrimitiveSpec
from shapes.randomize import RandomizeSpec, randomize, scanner_for, streams
from shapes.rendering import Sample, render_shape
from shapes.scanner import ScannerSpec
from shapes.settings import build, plain
from shapes.voxelize import VoxelSpec

SPLITS = ("train", "val", "test")
FORMATS = ("voxels", "points", "both")
CHUNK = 64  # shapes per task handed to a worker process


@dataclass(frozen=True)
class RimSpec:
    """A ring of floor left around the object's base, as a real segmentation leaves it.

    probability: chance that a shape keeps a rim; width: its width in metres, drawn uniformly.
    """

    probability: float = 0.5
    width: tuple[float, float] = (0.003, 0.015)

    def __post_init__(self):
        if not 0 <= self.probability <= 1:
            raise InputError(f"rim.probability must be in [0, 1], got {self.probability}")
        low, high = self.width
        if not 0 <= low <= high:
            raise InputError(f"rim.width must be a range 0 <= low <= high, got {[low, high]}")


@dataclass(frozen=True)
class DatasetSpec:
    """Everything that determines a dataset's content.

    proportions: relative weights of the classes, `other` (the negatives) included; a class left
        out weighs 0.
    negatives: the negative families an `other` shape is drawn from, uniformly.
    variants: per class, the negative families a share of its shapes is drawn from, labelled as
        the class ({"cylinder": {"cup": 0.25}}: a quarter of the cylinders are open-topped); a
        family drawn so is not also one of the negatives.
    randomize: the corruption families drawn into the samples of some splits (shapes.randomize);
        off by default, and where an old record has no such key.
    """

    seed: int = 0
    splits: dict = field(default_factory=lambda: {"train": 3000, "val": 800, "test": 300})
    proportions: dict = field(
        default_factory=lambda: {"cube": 8, "cylinder": 8, "cone": 4, "sphere": 6})
    negatives: tuple[str, ...] = DEFAULT_NEGATIVES
    variants: dict = field(default_factory=dict)
    views: tuple[int, int] = (1, 1)
    rim: RimSpec = field(default_factory=RimSpec)
    primitives: PrimitiveSpec = field(default_factory=PrimitiveSpec)
    scanner: ScannerSpec = field(default_factory=ScannerSpec)
    voxel: VoxelSpec = field(default_factory=VoxelSpec)
    randomize: RandomizeSpec = field(default_factory=RandomizeSpec)

    def __post_init__(self):
        if not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"seed must be a non-negative integer, got {self.seed!r}")
        unknown = set(self.splits) - set(SPLITS)
        if unknown:
            raise InputError(f"unknown split {sorted(unknown)[0]!r} (known: {', '.join(SPLITS)})")
        for split, size in self.splits.items():
            if not isinstance(size, int) or size <= 0:
                raise InputError(f"splits.{split} must be a positive integer, got {size!r}")
        class_weights(self.proportions)
        _check_negatives(self.negatives)
        _check_variants(self.variants, self.negatives if OTHER in self.classes else ())
        low, high = self.views
        if not 1 <= low <= high:
            raise InputError(f"views must be a range 1 <= low <= high, got {[low, high]}")
        unknown = set(self.randomize.splits) - set(SPLITS)
        if unknown:
            raise InputError(f"unknown split {sorted(unknown)[0]!r} in randomize.splits "
                             f"(known: {', '.join(SPLITS)})")
        if self.randomize.any_family and self.views != (1, 1):
            raise InputError(f"randomize needs one-view shapes; the recipe has views {[low, high]}")

    @classmethod
    def from_config(cls, config: Mapping) -> "DatasetSpec":
        """A spec from a plain or OmegaConf mapping of some of its fields (the rest default)."""
        config = plain(config)
        nested = {"rim": RimSpec, "primitives": PrimitiveSpec, "scanner": ScannerSpec,
                  "voxel": VoxelSpec, "randomize": RandomizeSpec}
        values = {}
        for name, value in config.items():
            if name not in {f.name for f in dataclasses.fields(cls)}:
                continue
            values[name] = build(nested[name], value, name) if name in nested else value
        if values.get("variants", {}) is None:  # the config's "none"
            values["variants"] = {}
        values = {k: tuple(v) if k in ("views", "negatives") and not isinstance(v, str) else v
                  for k, v in values.items()}
        return cls(**values)

    def to_config(self) -> dict:
        return plain(dataclasses.asdict(self))

    @property
    def classes(self) -> tuple[str, ...]:
        """The class names its labels index: CLASSES, and `other` after them if it weighs > 0."""
        return dataset_classes(self.proportions)


def dataset_classes(proportions: Mapping) -> tuple[str, ...]:
    """CLASSES, and `other` after them where the proportions give it a positive weight."""
    return OPEN_SET_CLASSES[:len(class_weights(proportions))]


def class_weights(proportions: Mapping) -> np.ndarray:
    """The proportions as a weight per class in CLASSES order, then `other`'s if it is positive;
    missing classes weigh 0."""
    unknown = set(proportions) - set(OPEN_SET_CLASSES)
    if unknown:
        raise InputError(f"unknown class {sorted(unknown)[0]!r} in proportions "
                         f"(known: {', '.join(OPEN_SET_CLASSES)})")
    weights = np.array([proportions.get(name, 0) for name in OPEN_SET_CLASSES], dtype=float)
    if not np.isfinite(weights).all() or (weights < 0).any():
        raise InputError(f"proportions must be finite and >= 0, got {dict(proportions)}")
    if weights.sum() == 0:
        raise InputError("proportions are all zero: give at least one class a positive weight")
    # Without `other` the weights, and so the labels, are those of the four-class datasets.
    return weights if weights[-1] > 0 else weights[:-1]


def _check_negatives(negatives):
    if isinstance(negatives, str) or not negatives:
        raise InputError(f"negatives must be a non-empty list of families "
                         f"(known: {', '.join(NEGATIVES)}), got {negatives!r}")
    for family in negatives:
        get_negative(family)
    repeated = sorted({f for f in negatives if negatives.count(f) > 1})
    if repeated:
        raise InputError(f"negatives lists {repeated[0]!r} more than once")


def _check_variants(variants: Mapping, negatives):
    if not isinstance(variants, Mapping):
        raise InputError(f"variants must map classes to {{family: share}}, got {variants!r}")
    for name, shares in variants.items():
        if name not in OPEN_SET_CLASSES[:-1]:
            raise InputError(f"unknown class {name!r} in variants "
                             f"(known: {', '.join(OPEN_SET_CLASSES[:-1])})")
        if not isinstance(shares, Mapping):
            raise InputError(f"variants.{name} must map families to shares, got {shares!r}")
        for family, share in shares.items():
            get_negative(family)
            if family in negatives:
                raise InputError(f"variants.{name}.{family}: {family!r} is also one of the "
                                 "negatives (a shape cannot be both)")
            if isinstance(share, bool) or not isinstance(share, int | float) or not 0 < share <= 1:
                raise InputError(f"variants.{name}.{family} must be a share in (0, 1], "
                                 f"got {share!r}")
        if sum(shares.values()) > 1:
            raise InputError(f"variants.{name}: shares sum to {sum(shares.values()):g} > 1")


def class_counts(total: int, proportions: Mapping) -> np.ndarray:
    """Shapes per class for a split of `total`: the proportions rounded by largest remainder."""
    weights = class_weights(proportions)
    exact = total * weights / weights.sum()
    counts = np.floor(exact).astype(int)
    remainder_order = np.argsort(-(exact - counts), kind="stable")
    counts[remainder_order[: total - counts.sum()]] += 1
    return counts


def split_labels(spec: DatasetSpec, split: str) -> np.ndarray:
    """The label of every sample of a split, in a seeded random order."""
    counts = class_counts(spec.splits[split], spec.proportions)
    labels = np.repeat(np.arange(len(counts)), counts)
    return np.random.default_rng([spec.seed, SPLITS.index(split)]).permutation(labels)


def generate_sample(spec: DatasetSpec, split: str, index: int) -> Sample:
    """Sample `index` of `split`, exactly as it is in the whole dataset."""
    if not 0 <= index < spec.splits[split]:
        raise InputError(f"sample {index} is out of range for split {split!r} "
                         f"of {spec.splits[split]}")
    return _render_sample(spec, split, index, split_labels(spec, split)[index])


def _render_sample(spec: DatasetSpec, split: str, index: int, label: int) -> Sample:
    rng = np.random.default_rng([spec.seed, SPLITS.index(split), index + 1])
    name = spec.classes[label]
    kind = spec.negatives[rng.integers(len(spec.negatives))] if name == OTHER else name
    if spec.variants.get(name):  # drawn only for a class with variants: other streams stay
        families, shares = zip(*spec.variants[name].items(), strict=True)
        pick = int(np.searchsorted(np.cumsum(shares), rng.random(), side="right"))
        kind = families[pick] if pick < len(families) else name
    randomized = spec.randomize.applies(split)
    if randomized:
        draws = streams(spec.seed, SPLITS.index(split), index)
        spec = replace(spec, scanner=scanner_for(spec, draws))
    sample = render_shape(kind, rng, spec)
    if name != OTHER and kind != name:
        sample = replace(sample, primitive=replace(sample.primitive, labelled=name))
    return randomize(sample, spec, draws) if randomized else sample


@dataclass
class Split:
    """A rendered split; the point arrays are present when points were asked for."""

    voxels: np.ndarray
    labels: np.ndarray
    points: list | None = None
    on_floor: list | None = None
    primitives: list | None = None


def generate(spec: DatasetSpec, workers: int = 0, points: bool = False,
             progress: bool = False) -> dict[str, Split]:
    """Render every split of `spec` on `workers` processes (0: one per core, 1: in this process)."""
    return dict(iter_splits(spec, workers, points, progress))


def iter_splits(spec: DatasetSpec, workers: int = 0, points: bool = False,
                progress: bool = False) -> Iterator[tuple[str, Split]]:
    """Render the splits of `spec`, yielding each one as soon as it is complete."""
    from tqdm import tqdm

    if not isinstance(workers, int) or workers < 0:
        raise InputError(f"workers must be an integer >= 0 (0: one per core), got {workers!r}")
    workers = workers or len(os.sched_getaffinity(0))
    tasks = [(split, start, min(start + CHUNK, size))
             for split, size in spec.splits.items() for start in range(0, size, CHUNK)]
    with contextlib.ExitStack() as stack:
        bar = stack.enter_context(tqdm(total=sum(spec.splits.values()), unit="shape",
                                       disable=not progress, leave=False))
        if workers == 1 or len(tasks) == 1:  # starting processes costs more than one chunk
            chunks = (_render_range(spec, *task, points) for task in tasks)
        else:
            # spawn, not fork: forking a process that runs Open3D's or JAX's thread pools can hang.
            pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"))
            stack.enter_context(pool)
            futures = [pool.submit(_render_range, spec, *task, points) for task in tasks]
            stack.callback(lambda: [future.cancel() for future in futures])
            chunks = (future.result() for future in futures)
        done = []
        for (split, _, stop), chunk in zip(tasks, chunks, strict=True):
            bar.update(len(chunk.labels))
            done.append(chunk)
            if stop == spec.splits[split]:
                yield split, _join(done, spec.voxel.size, points)
                done = []


def _render_range(spec: DatasetSpec, split: str, start: int, stop: int, points: bool) -> Split:
    """Samples start..stop-1 of a split, the grids bit-packed to cut the cost of sending them."""
    labels = split_labels(spec, split)
    samples = [_render_sample(spec, split, i, labels[i]) for i in range(start, stop)]
    return Split(
        voxels=np.packbits(np.stack([s.voxels for s in samples]), axis=-1),
        labels=labels[start:stop],
        points=[s.points for s in samples] if points else None,
        on_floor=[s.on_floor for s in samples] if points else None,
        primitives=[s.primitive for s in samples] if points else None)


def _join(chunks: list[Split], size: int, points: bool) -> Split:
    def joined(name):
        return [item for chunk in chunks for item in getattr(chunk, name)] if points else None

    packed = np.concatenate([chunk.voxels for chunk in chunks])
    return Split(voxels=np.unpackbits(packed, axis=-1, count=size),
                 labels=np.concatenate([chunk.labels for chunk in chunks]),
                 points=joined("points"), on_floor=joined("on_floor"),
                 primitives=joined("primitives"))


def write_dataset(spec: DatasetSpec, out, fmt: str = "voxels", workers: int = 0,
                  progress: bool = False) -> dict[str, Split]:
    """Render `spec` and write it to the folder `out`; returns the splits."""
    if fmt not in FORMATS:
        raise InputError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    out = Path(out)
    _check_writable(out)
    # A folder with the old dataset.yaml but some new files would look complete: remove it first.
    (out / "dataset.yaml").unlink(missing_ok=True)
    started = time.perf_counter()
    classes = spec.classes
    splits = {}
    for name, split in iter_splits(spec, workers, points=fmt != "voxels", progress=progress):
        splits[name] = split
        if fmt != "points":
            _save_npz(out / f"{name}.npz", voxels=split.voxels, labels=split.labels,
                      classes=np.array(classes))
        if fmt != "voxels":
            _save_npz(out / f"{name}_points.npz", **_points_arrays(split, classes))
    record = spec.to_config() | {
        "format": fmt,
        "counts": {name: dict(zip(classes, np.bincount(s.labels, minlength=len(classes)).tolist(),
                                  strict=True)) for name, s in splits.items()},
        "wall_s": round(time.perf_counter() - started, 3),
        "versions": versions(),
    }
    with atomic_path(out / "dataset.yaml") as tmp:
        tmp.write_text(yaml.safe_dump(record, sort_keys=False))
    return splits


def load_split(folder, split: str) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """voxels (N x s x s x s, uint8), labels (N), class names of a written split, validated."""
    folder = Path(folder)
    if not (folder / "dataset.yaml").is_file():
        raise InputError(f"{folder} is not a complete dataset (no dataset.yaml)")
    path = folder / f"{split}.npz"
    try:
        with np.load(path, allow_pickle=False) as data:
            voxels, labels, classes = data["voxels"], data["labels"], tuple(data["classes"])
    except FileNotFoundError:
        raise InputError(f"{path} does not exist") from None
    except (OSError, ValueError, KeyError) as error:
        raise InputError(f"{path} is not a voxgrasp split ({error})") from None
    if voxels.ndim != 4 or len(set(voxels.shape[1:])) != 1:
        raise InputError(f"{path}: voxels must be N x s x s x s, got shape {voxels.shape}")
    if labels.shape != (len(voxels),):
        raise InputError(f"{path}: {len(labels)} labels for {len(voxels)} grids")
    if len(labels) and (labels.min() < 0 or labels.max() >= len(classes)):
        raise InputError(f"{path}: labels must lie in 0..{len(classes) - 1}")
    return voxels, labels, classes


def load_points(folder, split: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    """points (all clouds' rows, float32), offsets (cloud i is rows offsets[i]:offsets[i+1]),
    labels and class names of a split written with points (format points or both)."""
    folder = Path(folder)
    if not (folder / "dataset.yaml").is_file():
        raise InputError(f"{folder} is not a complete dataset (no dataset.yaml)")
    path = folder / f"{split}_points.npz"
    if not path.is_file():
        raise InputError(f"{folder} has no points ({path.name}): generate it with points, "
                         f"python -m shapes.generate out={folder} format=both")
    try:
        with np.load(path, allow_pickle=False) as data:
            points, offsets = data["points"], data["offsets"]
            labels, classes = data["labels"], tuple(data["classes"])
    except (OSError, ValueError, KeyError) as error:
        raise InputError(f"{path} is not a voxgrasp points file ({error})") from None
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"{path}: points must be N x 3, got shape {points.shape}")
    if (offsets.shape != (len(labels) + 1,) or offsets[0] != 0 or offsets[-1] != len(points)
            or (np.diff(offsets) <= 0).any()):
        raise InputError(f"{path}: offsets do not cut {len(points)} points into {len(labels)} "
                         "non-empty clouds")
    if len(labels) and (labels.min() < 0 or labels.max() >= len(classes)):
        raise InputError(f"{path}: labels must lie in 0..{len(classes) - 1}")
    return points, offsets, labels, classes


DATA_PACKAGES = ("numpy", "scipy", "open3d-cpu", "open3d")


@functools.cache
def generator_source() -> str:
    """A digest of the generator's code (every module of the `shapes` package): a cached dataset
    is keyed by its recipe and this, so that a change to how shapes are drawn is not read from
    a dataset the old code made."""
    digest = hashlib.sha256()
    package = Path(__file__).parent
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def versions(packages=DATA_PACKAGES) -> dict:
    """Versions of Python and of the installed `packages` (read without importing them);
    Open3D's CPU wheel is reported as open3d."""
    found = {"python": platform.python_version()}
    for name in packages:
        with contextlib.suppress(metadata.PackageNotFoundError):
            found[name.removesuffix("-cpu")] = metadata.version(name)
    return found


def _points_arrays(split: Split, classes: tuple[str, ...]) -> dict:
    """The points file's arrays. dims, rotation and translation place a primitive, or a
    negative's bounding box in its own frame; with `other` or variants, `family` names each
    shape's kind (its class for a primitive)."""
    sizes = [len(p) for p in split.points]
    arrays = {
        "points": np.concatenate(split.points).astype(np.float32),
        "offsets": np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
        "on_floor": np.concatenate(split.on_floor).astype(np.uint8),
        "labels": split.labels,
        "classes": np.array(classes),
        "dims": np.stack([p.dims for p in split.primitives]),
        "rotation": np.stack([p.rotation for p in split.primitives]),
        "translation": np.stack([p.translation for p in split.primitives]),
    }
    kinds = [p.kind for p in split.primitives]
    if OTHER in classes or kinds != [classes[label] for label in split.labels]:
        arrays["family"] = np.array(kinds)
    return arrays


def _save_npz(path: Path, **arrays):
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, **arrays)


def _check_writable(out: Path):
    try:
        out.mkdir(parents=True, exist_ok=True)
        with atomic_path(out / ".write-test"):
            pass
        (out / ".write-test").unlink()
    except OSError as error:
        raise InputError(f"cannot write to out={out}: {error.strerror or error}") from None
