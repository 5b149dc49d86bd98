"""Shapes placed in the world: the ranges they are drawn from, a resting pose on the floor.

A `Primitive` is one of the four classes, a `Negative` a shape of a negative family (labelled
`other`, or the class a recipe draws the family as: `shapes.dataset.DatasetSpec.variants`). What
differs between kinds of shape (mesh, dimensions, surface distance, ...) is in `shapes.kinds`;
see there for the local frame and `dims`. The world frame has the floor at
z = 0 with z up; every sampled shape rests on the floor, centred above the origin.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from shapes.errors import InputError
from shapes.kinds import (
    CLASSES,
    KINDS,
    NEGATIVES,
    OPEN_SET_CLASSES,
    OTHER,
    Kind,
    NegativeKind,
    ShapeKind,
    get_kind,
    get_negative,
)

ATTITUDES = ("standing", "lying", "tipped")


@dataclass(frozen=True)
class PrimitiveSpec:
    """Ranges the random primitives are drawn from (lengths in metres, angles in degrees).

    size: the largest extent of the shape (of a negative's too).
    box_aspect: each of a box's two shorter sides over its longest (log-uniform).
    cube_probability: chance that a box is an exact cube.
    cylinder_aspect, cone_aspect: height over diameter (log-uniform).
    attitude: relative weights of standing (axis up), lying (on its side) and tipped (leaning on
        an edge, the axis tilted by an angle drawn from tipped_deg); for negatives too.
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
    def shape(self) -> Kind:
        return get_kind(self.kind)

    @property
    def label(self) -> int:
        return CLASSES.index(self.kind)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """World-frame triangle mesh: float32 vertices (V x 3), uint32 triangles (T x 3)."""
        vertices, triangles = self.shape.unit_mesh
        world = (vertices * self.dims) @ self.rotation.T + self.translation
        return world.astype(np.float32), triangles

    def to_local(self, points: np.ndarray) -> np.ndarray:
        return (points - self.translation) @ self.rotation

    def surface_distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance of world points to the ideal (untessellated) surface."""
        return self.shape.surface_distance(self.to_local(points), self.dims)

    def sample_surface(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """`count` points spread uniformly over the surface (of its mesh), world frame."""
        return sample_surface(self.mesh(), count, rng)

    def parameters(self) -> dict:
        """The primitive in its kind's own terms (see each kind's `parameters`)."""
        return self.shape.parameters(self)


def sample_primitive(kind: str, rng: np.random.Generator, spec: PrimitiveSpec) -> Primitive:
    """A random primitive of class `kind` resting on the floor in a random attitude and yaw."""
    shape = get_kind(kind)
    dims = shape.sample_dims(rng, spec)
    rotation, translation = _resting_pose(shape, dims, shape.unit_mesh[0] * dims, rng, spec)
    return Primitive(kind, dims, rotation, translation)


@dataclass(frozen=True)
class Negative:
    """A shape of a negative family placed in the world: its own mesh in its local frame (centred
    on its bounding box, `dims` the box's extents); world = rotation @ local + translation.
    `labelled`: the class it counts as, `other` unless a recipe draws the family as one of the
    four."""

    kind: str
    vertices: np.ndarray
    triangles: np.ndarray
    dims: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    labelled: str = OTHER

    @property
    def shape(self) -> NegativeKind:
        return get_negative(self.kind)

    @property
    def label(self) -> int:
        return OPEN_SET_CLASSES.index(self.labelled)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """World-frame triangle mesh: float32 vertices (V x 3), uint32 triangles (T x 3)."""
        world = self.vertices @ self.rotation.T + self.translation
        return world.astype(np.float32), self.triangles

    def sample_surface(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """`count` points spread uniformly over the surface of its mesh, world frame."""
        return sample_surface(self.mesh(), count, rng)


def triangle_areas(mesh) -> np.ndarray:
    """The area of each triangle of a (vertices, triangles) mesh."""
    vertices, triangles = mesh
    corners = vertices.astype(float)[triangles]
    return 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                         corners[:, 2] - corners[:, 0]), axis=1)


def sample_surface(mesh, count: int, rng: np.random.Generator) -> np.ndarray:
    """`count` points spread uniformly over the surface of a (vertices, triangles) mesh."""
    vertices, triangles = mesh
    corners = vertices.astype(float)[triangles]
    areas = triangle_areas(mesh)
    which = rng.choice(len(triangles), count, p=areas / areas.sum())
    u, v = rng.random((2, count))
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    a, b, c = corners[which].transpose(1, 0, 2)
    return a + u[:, None] * (b - a) + v[:, None] * (c - a)


def sample_negative(family: str, rng: np.random.Generator, spec: PrimitiveSpec) -> Negative:
    """A random shape of a negative family resting on the floor in a random attitude and yaw."""
    shape = get_negative(family)
    vertices, triangles = shape.local_mesh(rng, spec)
    dims = vertices.max(axis=0) - vertices.min(axis=0)
    rotation, translation = _resting_pose(shape, dims, vertices, rng, spec)
    return Negative(family, vertices, triangles, dims, rotation, translation)


def sample_shape(name: str, rng: np.random.Generator,
                 spec: PrimitiveSpec) -> Primitive | Negative:
    """A random shape of a primitive class or of a negative family, by its name."""
    if name in NEGATIVES:
        return sample_negative(name, rng, spec)
    if name not in KINDS:
        raise InputError(f"unknown shape {name!r} (known: {', '.join([*KINDS, *NEGATIVES])})")
    return sample_primitive(name, rng, spec)


def _resting_pose(shape: ShapeKind, dims: np.ndarray, local: np.ndarray,
                  rng: np.random.Generator, spec: PrimitiveSpec):
    """A random attitude and yaw for a shape with local-frame vertices `local`, and the
    translation that sets it on the floor: rotation, translation."""
    names = list(spec.attitude)
    weights = np.array([spec.attitude[n] for n in names], dtype=float)
    attitude = names[rng.choice(len(names), p=weights / weights.sum())]
    tilt = shape.tilt(attitude, dims, rng, spec)
    spin = rng.uniform(0, 2 * math.pi)
    yaw = rng.uniform(0, 2 * math.pi)
    rotation = _rot_z(yaw) @ _rot_x(tilt) @ _rot_z(spin)
    translation = np.array([0.0, 0.0, -(local @ rotation.T)[:, 2].min()])
    return rotation, translation


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
