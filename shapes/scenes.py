"""Synthetic scenes: several primitives on a bumpy floor, scanned from several views and merged,
with per-point ground truth (which object each point belongs to)."""

from dataclasses import dataclass, field

import numpy as np

from shapes import CLASSES
from shapes.primitives import Primitive, PrimitiveSpec, sample_primitive
from shapes.scanner import FLOOR_ID, ScannerSpec, random_camera, scan


@dataclass(frozen=True)
class SceneSpec:
    """objects: how many, drawn from `classes`; area: side of the square they stand in (m);
    bumps: the floor's height noise (m); views: merged scans. The scanner sees the whole scene,
    so it may cast more rays across than when it scans one shape."""

    objects: int = 3
    classes: tuple[str, ...] = CLASSES
    area: float = 0.6
    bumps: float = 0.003
    views: int = 4
    primitives: PrimitiveSpec = field(default_factory=lambda: PrimitiveSpec(size=(0.06, 0.2)))
    scanner: ScannerSpec = field(default_factory=lambda: ScannerSpec(
        distance=(0.8, 1.2), elevation=(35.0, 70.0), max_rays_across=500))


@dataclass(frozen=True)
class Scene:
    points: np.ndarray  # merged views
    object_id: np.ndarray  # per point: 0 for the floor, i + 1 for primitives[i]
    primitives: list[Primitive]
    cameras: np.ndarray


def make_scene(rng: np.random.Generator, spec: SceneSpec = SceneSpec()) -> Scene:
    primitives = _place(rng, spec)
    meshes = [p.mesh() for p in primitives]
    floor = _bumpy_floor(rng, spec.area * 1.5, spec.bumps)
    target = np.array([0.0, 0.0, 0.05])
    radius = spec.area * 0.75
    views = [scan(meshes, random_camera(rng, target, spec.scanner), target, radius, rng,
                  spec.scanner, floor=floor) for _ in range(spec.views)]
    points = np.concatenate([v.points for v in views])
    ids = np.concatenate([v.mesh_ids for v in views])
    return Scene(points, np.where(ids == FLOOR_ID, 0, ids), primitives,
                 np.array([v.camera for v in views]))


def _place(rng, spec) -> list[Primitive]:
    """Primitives at random spots in the area, their footprints (circles) apart."""
    placed, circles = [], []
    while len(placed) < spec.objects:
        kind = spec.classes[rng.integers(len(spec.classes))]
        primitive = sample_primitive(kind, rng, spec.primitives)
        vertices, _ = primitive.mesh()
        reach = float(np.linalg.norm(vertices[:, :2], axis=1).max())
        for _ in range(100):
            spot = rng.uniform(-spec.area / 2 + reach, spec.area / 2 - reach, 2) \
                if spec.area / 2 > reach else np.zeros(2)
            if all(np.linalg.norm(spot - c) > reach + r + 0.03 for c, r in circles):
                break
        else:
            continue
        circles.append((spot, reach))
        placed.append(Primitive(kind, primitive.dims, primitive.rotation,
                                primitive.translation + np.r_[spot, 0.0]))
    return placed


def _bumpy_floor(rng, size, bumps, cells=40):
    u = np.linspace(-size / 2, size / 2, cells + 1)
    x, y = np.meshgrid(u, u, indexing="ij")
    z = rng.normal(0, bumps, x.shape)
    z[cells // 4: 3 * cells // 4, cells // 4: 3 * cells // 4] = np.minimum(
        z[cells // 4: 3 * cells // 4, cells // 4: 3 * cells // 4], 0)  # objects do not float
    vertices = np.stack([x.ravel(), y.ravel(), z.ravel()], 1).astype(np.float32)
    index = np.arange((cells + 1) ** 2).reshape(cells + 1, cells + 1)
    a, b, c, d = (index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:])
    triangles = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                                np.stack([a, c, d], -1).reshape(-1, 3)]).astype(np.uint32)
    return vertices, triangles
