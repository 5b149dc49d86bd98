"""Fixed-size point sets for point networks, normalised as the voxelizer normalises its grids.

A point set is `count` points of one shape in the "up" frame, centred and scaled by the voxelizer's
settings (shapes.voxelize.grid_offsets) and expressed in units of half the grid's side, so a point
on the grid's face lies at +-1 and a network sees the cues a grid shows. A cloud with fewer points
is sampled with replacement; every draw comes from the generator it is given, so sets are seeded.
"""

import itertools

import numpy as np

from shapes import InputError
from shapes.voxelize import VoxelSpec, grid_offsets


def normalise(points: np.ndarray, spec: VoxelSpec) -> np.ndarray:
    """`points` (N x 3) centred and scaled as `voxelize` grids them, in half-grid units; points
    the voxelizer drops (outside the grid, with scale "magnify") are dropped too."""
    unit = grid_offsets(points, spec) / (spec.size / 2)
    inside = np.all(np.abs(unit) < 1, axis=1)
    if not inside.any():
        raise InputError("no point of the cloud falls inside the grid")
    return unit[inside]


def sample(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """`count` of `points` as float32, without replacement where there are enough."""
    index = rng.choice(len(points), count, replace=len(points) < count)
    return points[index].astype(np.float32)


def point_set(points: np.ndarray, count: int, spec: VoxelSpec,
              rng: np.random.Generator) -> np.ndarray:
    """A cloud's point set: normalised, then `count` points drawn."""
    return sample(normalise(points, spec), count, rng)


def grid_point_set(grid: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """The point set of an occupancy grid: `count` of its occupied voxels' centres, in half-grid
    units (the grid is centred and scaled already)."""
    return sample(voxel_centres(grid) / (grid.shape[0] / 2), count, rng)


def voxel_centres(grid: np.ndarray) -> np.ndarray:
    """The centres of a grid's occupied voxels, in voxel units about the grid's centre."""
    occupied = np.argwhere(grid)
    if not len(occupied):
        raise InputError("an occupancy grid is empty")
    return occupied + 0.5 - np.array(grid.shape) / 2


def split_point_sets(points: np.ndarray, offsets: np.ndarray, count: int, spec: VoxelSpec,
                     seed: int) -> np.ndarray:
    """The point sets (N x count x 3) of a points file's clouds (`points` cut at `offsets`),
    set i drawn with the generator seeded by (seed, i)."""
    return np.stack([point_set(points[start:stop], count, spec, np.random.default_rng([seed, i]))
                     for i, (start, stop) in enumerate(itertools.pairwise(offsets))])
