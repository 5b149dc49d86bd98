"""Training-time randomization: the effects the robustness benchmark corrupts with, drawn into the
generated samples so that the classifier learns them (`DatasetSpec.randomize`).

Each family of `shapes.corruptions` hits a sample with its `probability`, independently of the
others, at a continuous severity drawn uniformly from its `severity` range (within 1..5; the level
is interpolated linearly in the family's table, so 1 and 5 are the benchmark's severities 1 and 5).
The families apply in ORDER: surfaces first, then what removes points, then what moves them;
`tilted_remnant` replaces the floor left so far, as the benchmark's family does; `scale_mode`,
last, voxelizes the sample at a fixed scale instead of fitting it to the grid. A randomized
sample's scanner noise model is drawn uniformly from `noise_models` (empty: the recipe's own).

Only the `splits` named are randomized (the test split stays clean, so a recipe's own test is
measured without its randomization). The draws come from streams of their own, derived from
(seed, split, index) and a tag, never the benchmark's `shapes.corruptions.stream`: a sample's
unrandomized part is drawn as before, and the benchmark stays a held-out test.
"""

import zlib
from dataclasses import dataclass, field, replace

import numpy as np

from shapes import InputError
from shapes.corruptions import FAMILIES, SEVERITIES
from shapes.rendering import Sample
from shapes.scanner import NOISE_MODELS
from shapes.voxelize import voxelize

ORDER = ("rim", "floor_patch", "tilted_remnant", "neighbour_fragment",
         "occlusion", "band_occlusion", "dropout", "density", "noise", "up_error", "scale_mode")
TAG = zlib.crc32(b"randomize")


@dataclass(frozen=True)
class FamilyDraw:
    """How often a family hits a sample, and the range its severity is drawn from."""

    probability: float = 0.0
    severity: tuple[float, float] = (1.0, 5.0)

    def check(self, name: str):
        if not isinstance(self.probability, int | float) or not 0 <= self.probability <= 1:
            raise InputError(f"randomize.families.{name}.probability must be in [0, 1], "
                             f"got {self.probability!r}")
        low, high = self.severity
        if not SEVERITIES[0] <= low <= high <= SEVERITIES[-1]:
            raise InputError(f"randomize.families.{name}.severity must be a range in "
                             f"[{SEVERITIES[0]}, {SEVERITIES[-1]}], got {[low, high]}")


@dataclass(frozen=True)
class RandomizeSpec:
    """families: a FamilyDraw (or its mapping) per family of ORDER; one left out never applies.
    splits: the splits randomized. noise_models: the scanner noise models a randomized sample
    draws from (empty: the scanner's own). The default randomizes nothing."""

    families: dict = field(default_factory=dict)
    splits: tuple[str, ...] = ("train", "val")
    noise_models: tuple[str, ...] = ()

    def __post_init__(self):
        unknown = set(self.families) - set(ORDER)
        if unknown:
            raise InputError(f"unknown randomize family {sorted(unknown)[0]!r} "
                             f"(known: {', '.join(ORDER)})")
        draws = {name: _draw(self.families.get(name, {}), name) for name in ORDER}
        for name, draw in draws.items():
            draw.check(name)
        object.__setattr__(self, "families", draws)
        if isinstance(self.splits, str):
            raise InputError(f"randomize.splits must be a list of splits, got {self.splits!r}")
        object.__setattr__(self, "splits", tuple(self.splits))
        if isinstance(self.noise_models, str) or not set(self.noise_models) <= set(NOISE_MODELS):
            raise InputError(f"randomize.noise_models must be a list of "
                             f"{', '.join(NOISE_MODELS)}, got {self.noise_models!r}")
        object.__setattr__(self, "noise_models", tuple(self.noise_models))

    @property
    def any_family(self) -> bool:
        """Whether any family applies (they need one-view samples)."""
        return any(draw.probability > 0 for draw in self.families.values())

    def applies(self, split: str) -> bool:
        return split in self.splits and (self.any_family or bool(self.noise_models))


def _draw(value, name: str) -> FamilyDraw:
    if isinstance(value, FamilyDraw):
        return value
    if not isinstance(value, dict) or set(value) - {"probability", "severity"}:
        raise InputError(f"randomize.families.{name} must be a mapping of probability and "
                         f"severity, got {value!r}")
    return FamilyDraw(**{k: tuple(v) if k == "severity" else v for k, v in value.items()})


def streams(seed: int, split_index: int, index: int) -> dict[str, np.random.Generator]:
    """The randomization's streams of sample `index` of a split: one per family of ORDER and one
    for the noise model, each independent of the others' probabilities."""
    return {name: np.random.default_rng([seed, split_index, index + 1, TAG, zlib.crc32(
        name.encode())]) for name in (*ORDER, "noise_model")}


def scanner_for(spec, draws: dict[str, np.random.Generator]):
    """The recipe's scanner with the noise model drawn for this sample (or as it is)."""
    models = spec.randomize.noise_models
    if not models:
        return spec.scanner
    return replace(spec.scanner, noise_model=models[draws["noise_model"].integers(len(models))])


def randomize(sample: Sample, spec, draws: dict[str, np.random.Generator]) -> Sample:
    """`sample` (rendered by the recipe `spec`) with the families drawn for it applied, in ORDER,
    and voxelized again when any applied."""
    if not spec.randomize.any_family:
        return sample
    rendered, voxel = sample, spec.voxel
    for name in ORDER:
        draw, rng = spec.randomize.families[name], draws[name]
        # Both draws are made whether or not the family applies, so a sample's severity does
        # not depend on its probability.
        hits, severity = rng.random() < draw.probability, rng.uniform(*draw.severity)
        if hits:
            family = FAMILIES[name]
            level = float(np.interp(severity, SEVERITIES, family.levels))
            points, on_floor = family.at_level(sample, level, rng, spec)
            sample = replace(sample, points=points.astype(np.float32), on_floor=on_floor)
            voxel = family.grid(voxel, level)
    if sample is rendered:  # nothing applied: its grid is the one rendered
        return sample
    return replace(sample, voxels=voxelize(sample.points, voxel))
