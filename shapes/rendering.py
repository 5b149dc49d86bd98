"""Rendering one shape: a random primitive or negative scanned on the floor, the floor around it
trimmed to a rim, and the points voxelized (`render_shape`, giving a `Sample`).

Shared by the dataset generator (`shapes.dataset`) and the corruptions (`shapes.corruptions`),
which re-scan a sample's scene from its camera.
"""

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from shapes.primitives import Negative, Primitive, sample_shape
from shapes.scanner import FLOOR_ID, random_camera, scan
from shapes.voxelize import voxelize

if TYPE_CHECKING:
    from shapes.dataset import DatasetSpec

MIN_OBJECT_POINTS = 20


@dataclass(frozen=True)
class Sample:
    """One rendered shape: its points (world frame, floor at z = 0), which are not the object's
    (`on_floor`: the floor; in a randomized sample also remnants and neighbours), its grid, and the
    position of the camera of each view (views x 3). `primitive` is the shape scanned: a
    Primitive, or a Negative for the class `other`."""

    primitive: Primitive | Negative
    points: np.ndarray
    on_floor: np.ndarray
    voxels: np.ndarray
    cameras: np.ndarray

    @property
    def label(self) -> int:
        return self.primitive.label


def render_shape(kind: str, rng: np.random.Generator, spec: "DatasetSpec") -> Sample:
    """A random shape of a primitive class or negative family `kind`, scanned from random
    viewpoints and voxelized."""
    primitive = sample_shape(kind, rng, spec.primitives)
    vertices, triangles = primitive.mesh()
    target, radius = aim(vertices)
    rim = rng.uniform(*spec.rim.width) if rng.random() < spec.rim.probability else 0.0
    n_views = int(rng.integers(spec.views[0], spec.views[1] + 1))
    while True:
        views = [scan([(vertices, triangles)], random_camera(rng, target, spec.scanner), target,
                      radius, rng, spec.scanner, margin=rim)
                 for _ in range(n_views)]
        points = np.concatenate([v.points for v in views])
        on_floor = np.concatenate([v.mesh_ids for v in views]) == FLOOR_ID
        if (~on_floor).sum() >= MIN_OBJECT_POINTS:
            break
    points, on_floor = keep_rim(points, on_floor, rim)
    return Sample(primitive, points.astype(np.float32), on_floor, voxelize(points, spec.voxel),
                  np.array([v.camera for v in views]))


def aim(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """Where the camera looks at a mesh (its bounding box's centre) and the radius of the sphere
    around that point which holds the mesh."""
    target = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
    return target, float(np.linalg.norm(vertices - target, axis=1).max())


def keep_rim(points, on_floor, width):
    """Drop floor points farther than `width` from every object point."""
    floor = np.flatnonzero(on_floor)
    # Only object points low enough can lie within `width` of the (noisy) floor.
    low = points[~on_floor & (points[:, 2] < width + np.abs(points[floor, 2]).max(initial=0))]
    if width > 0 and len(floor) and len(low):
        from scipy.spatial import cKDTree

        distance, _ = cKDTree(low).query(points[floor], distance_upper_bound=width)
        floor = floor[np.isfinite(distance)]
    else:
        floor = floor[:0]
    keep = ~on_floor
    keep[floor] = True
    return points[keep], on_floor[keep]
