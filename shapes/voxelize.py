"""The voxelizer: a point cloud to a cubic occupancy grid (the thesis' Algorithm 4).

One function serves the dataset generator and the scene pipeline, so synthetic and real clusters
are gridded identically. Points are expected in a frame whose z axis is "up" (the support plane's
normal); the grid's axes are x, y, z in that order.
"""

from dataclasses import dataclass
from typing import Literal

import numpy as np

from shapes import InputError

MIN_GRID = 8


@dataclass(frozen=True)
class VoxelSpec:
    """How points map to voxels.

    size: voxels per side.
    scale: "fit" scales the cloud so its extent fills the grid, keeping proportions; "magnify" is
        the thesis' fixed scale, one voxel = 1 / magnification in the cloud's units (points that
        then fall outside the grid are dropped).
    center: the point of the cloud placed at the grid's centre: "mass" (its centre of mass, as in
        Algorithm 4) or "box" (the centre of its axis-aligned bounding box).
    """

    size: int = 30
    scale: Literal["fit", "magnify"] = "fit"
    magnification: float = 8.0
    center: Literal["mass", "box"] = "mass"

    def __post_init__(self):
        if not isinstance(self.size, int) or self.size < MIN_GRID:
            raise InputError(f"voxel.size must be an integer >= {MIN_GRID}, got {self.size!r}")
        if self.scale not in ("fit", "magnify"):
            raise InputError(f"voxel.scale must be 'fit' or 'magnify', got {self.scale!r}")
        if self.center not in ("mass", "box"):
            raise InputError(f"voxel.center must be 'mass' or 'box', got {self.center!r}")
        if not self.magnification > 0:
            raise InputError(f"voxel.magnification must be > 0, got {self.magnification!r}")


def voxelize(points: np.ndarray, spec: VoxelSpec = VoxelSpec()) -> np.ndarray:
    """Occupancy grid of `points` (N x 3): uint8, spec.size^3, 1 where at least one point falls."""
    index = np.floor(grid_offsets(points, spec) + spec.size / 2).astype(np.int64)
    inside = np.all((index >= 0) & (index < spec.size), axis=1)
    grid = np.zeros((spec.size,) * 3, dtype=np.uint8)
    grid[tuple(index[inside].T)] = 1
    return grid


def grid_offsets(points: np.ndarray, spec: VoxelSpec = VoxelSpec()) -> np.ndarray:
    """`points` (N x 3) in voxel units about the grid's centre: centred and scaled by `spec`."""
    points = check_points(points)
    if spec.center == "mass":
        center = points.mean(axis=0)
    else:
        center = (points.min(axis=0) + points.max(axis=0)) / 2
    offsets = points - center
    if spec.scale == "fit":
        reach = np.abs(offsets).max()
        # The farthest point lands just inside the grid's face instead of on the next voxel.
        per_unit = spec.size / 2 * (1 - 1e-6) / reach if reach > 0 else 1.0
    else:
        per_unit = spec.magnification
    return offsets * per_unit


def check_points(points) -> np.ndarray:
    """`points` as a float64 N x 3 array with N >= 1 and all finite, or an InputError saying why."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"expected points of shape (N, 3), got {points.shape}")
    if len(points) == 0:
        raise InputError("the point cloud is empty")
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        raise InputError(f"the point cloud has {int(bad.sum())} non-finite points of {len(points)}")
    return points
