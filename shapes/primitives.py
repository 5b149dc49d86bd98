"""The four primitives: random dimensions, a resting pose on the floor, meshes, surface distance.

A primitive's local frame has its axis (cylinder, cone) along z and the centre of its bounding box
at the origin; `dims` are the full extents along local x, y, z. The world frame has the floor at
z = 0 with z up; every sampled primitive rests on the floor, centred above the origin.
"""

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from shapes import CLASSES, InputError

ATTITUDES = ("standing", "lying", "tipped")


@dataclass(frozen=True)
class PrimitiveSpec:
    """Ranges the random primitives are drawn from (lengths in metres, angles in degrees).

    size: the largest extent of the shape.
    box_aspect: each of a box's two shorter sides over its longest (log-uniform).
    cube_probability: chance that a box is an exact cube.
    cylinder_aspect, cone_aspect: height over diameter (log-uniform).
    attitude: relative weights of standing (axis up), lying (on its side) and tipped (leaning on
        an edge, the axis tilted by an angle drawn from tipped_deg).
    """

    size: tuple[float, float] = (0.05, 0.30)
    box_aspect: tuple[float, float] = (0.15, 1.0)
    cube_probability: float = 0.15
    cylinder_aspect: tuple[float, float] = (0.3, 3.0)
    cone_aspect: tuple[float, float] = (0.4, 3.0)
    attitude: dict = field(default_factory=lambda: {"standing": 0.5, "lying": 0.3, "tipped": 0.2})
    tipped_deg: tuple[float, float] = (10.0, 80.0)

    def __post_init__(self):
        for name in ("size", "box_aspect", "cylinder_aspect", "cone_aspect", "tipped_deg"):
            low, high = getattr(self, name)
            if not 0 < low <= high:
                raise InputError(f"primitives.{name} must be a range 0 < low <= high, "
                                 f"got {[low, high]}")
        unknown = set(self.attitude) - set(ATTITUDES)
        if unknown:
            raise InputError(f"unknown attitude {sorted(unknown)[0]!r} in primitives.attitude "
                             f"(known: {', '.join(ATTITUDES)})")
        weights = list(self.attitude.values())
        if any(w < 0 for w in weights) or sum(weights) <= 0:
            raise InputError("primitives.attitude weights must be >= 0 and not all zero")


@dataclass(frozen=True)
class Primitive:
    """One shape placed in the world: world = rotation @ local + translation."""

    kind: str
    dims: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray

    @property
    def label(self) -> int:
        return CLASSES.index(self.kind)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """World-frame triangle mesh: float32 vertices (V x 3), uint32 triangles (T x 3)."""
        vertices, triangles = unit_mesh(self.kind)
        world = (vertices * self.dims) @ self.rotation.T + self.translation
        return world.astype(np.float32), triangles

    def to_local(self, points: np.ndarray) -> np.ndarray:
        return (points - self.translation) @ self.rotation

    def surface_distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance of world points to the ideal (untessellated) surface."""
        return SURFACE_DISTANCE[self.kind](self.to_local(points), self.dims)


@functools.cache
def unit_mesh(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """A mesh of the primitive with unit dims, centred on its bounding box, axis along z."""
    import open3d as o3d

    if kind == "cube":
        mesh = o3d.geometry.TriangleMesh.create_box(1.0, 1.0, 1.0)
        shift = -0.5
    elif kind == "cylinder":
        mesh = o3d.geometry.TriangleMesh.create_cylinder(0.5, 1.0, resolution=48, split=1)
        shift = 0.0
    elif kind == "cone":
        mesh = o3d.geometry.TriangleMesh.create_cone(0.5, 1.0, resolution=48, split=1)
        shift = np.array([0.0, 0.0, -0.5])
    elif kind == "sphere":
        mesh = o3d.geometry.TriangleMesh.create_sphere(0.5, resolution=24)
        shift = 0.0
    else:
        raise InputError(f"unknown class {kind!r} (known: {', '.join(CLASSES)})")
    vertices = np.asarray(mesh.vertices) + shift
    return vertices, np.asarray(mesh.triangles, dtype=np.uint32)


def sample_primitive(kind: str, rng: np.random.Generator, spec: PrimitiveSpec) -> Primitive:
    """A random primitive of class `kind` resting on the floor in a random attitude and yaw."""
    dims = _sample_dims(kind, rng, spec)
    names = list(spec.attitude)
    weights = np.array([spec.attitude[n] for n in names], dtype=float)
    attitude = names[rng.choice(len(names), p=weights / weights.sum())]
    tilt = _tilt(kind, attitude, dims, rng, spec)
    spin = rng.uniform(0, 2 * math.pi)
    yaw = rng.uniform(0, 2 * math.pi)
    rotation = _rot_z(yaw) @ _rot_x(tilt) @ _rot_z(spin)
    vertices = (unit_mesh(kind)[0] * dims) @ rotation.T
    translation = np.array([0.0, 0.0, -vertices[:, 2].min()])
    return Primitive(kind, dims, rotation, translation)


def _sample_dims(kind: str, rng: np.random.Generator, spec: PrimitiveSpec) -> np.ndarray:
    size = rng.uniform(*spec.size)
    if kind == "cube":
        if rng.random() < spec.cube_probability:
            return np.full(3, size)
        sides = [1.0, _log_uniform(rng, spec.box_aspect), _log_uniform(rng, spec.box_aspect)]
        return size * rng.permutation(np.array(sides))
    if kind in ("cylinder", "cone"):
        aspect = _log_uniform(rng, spec.cylinder_aspect if kind == "cylinder" else spec.cone_aspect)
        diameter, height = (size, size * aspect) if aspect <= 1 else (size / aspect, size)
        return np.array([diameter, diameter, height])
    if kind == "sphere":
        return np.full(3, size)
    raise InputError(f"unknown class {kind!r} (known: {', '.join(CLASSES)})")


def _tilt(kind, attitude, dims, rng, spec) -> float:
    """Angle of the local z axis from the world's up."""
    if attitude == "standing" or kind == "sphere":
        return 0.0
    if attitude == "tipped":
        return math.radians(rng.uniform(*spec.tipped_deg))
    if kind == "cone":
        # A cone on its side rests on a generator line: the apex dips by the half-angle.
        return math.pi / 2 + math.atan2(dims[0] / 2, dims[2])
    return math.pi / 2


def _log_uniform(rng: np.random.Generator, bounds) -> float:
    low, high = bounds
    return float(np.exp(rng.uniform(np.log(low), np.log(high))))


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _box_distance(local, dims):
    q = np.abs(local) - dims / 2
    outside = np.linalg.norm(np.maximum(q, 0), axis=1)
    inside = np.minimum(q.max(axis=1), 0)
    return np.abs(outside + inside)


def _cylinder_distance(local, dims):
    radius, half = dims[0] / 2, dims[2] / 2
    q = np.stack([np.hypot(local[:, 0], local[:, 1]) - radius, np.abs(local[:, 2]) - half], 1)
    outside = np.linalg.norm(np.maximum(q, 0), axis=1)
    inside = np.minimum(q.max(axis=1), 0)
    return np.abs(outside + inside)


def _cone_distance(local, dims):
    """Distance to a cone with apex at z = +h/2 and base disc (radius r) at z = -h/2."""
    radius, height = dims[0] / 2, dims[2]
    rho = np.hypot(local[:, 0], local[:, 1])
    z = local[:, 2] + height / 2  # 0 at the base, height at the apex
    # Distance to the lateral segment from (radius, 0) to (0, height) in the (rho, z) half-plane.
    seg = np.array([-radius, height])
    t = np.clip(((rho - radius) * seg[0] + z * seg[1]) / (seg @ seg), 0, 1)
    lateral = np.hypot(rho - (radius + t * seg[0]), z - t * seg[1])
    base = np.hypot(np.maximum(rho - radius, 0), z)
    return np.minimum(lateral, base)


def _sphere_distance(local, dims):
    return np.abs(np.linalg.norm(local, axis=1) - dims[0] / 2)


SURFACE_DISTANCE = {
    "cube": _box_distance,
    "cylinder": _cylinder_distance,
    "cone": _cone_distance,
    "sphere": _sphere_distance,
}
