"""What a shape kind is, and the geometry several kinds share.

`ShapeKind` is what the generator needs of every kind, primitive or not: its name, the class it is
labelled as and how it tilts in an attitude. `Kind` is a primitive kind (the four classes): a unit
mesh scaled by `dims`, its ideal surface, and what the pipeline fits, publishes and grasps.

A primitive's local frame has its axis (cylinder, cone) along z and the centre of its bounding box
at the origin; `dims` are the full extents along local x, y, z. Methods that take a `primitive`
take a `shapes.primitives.Primitive` (kind, dims, rotation, translation; world = rotation @ local
+ translation).
"""

import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

# A pair of grasp contacts (2 x 3) and the outward surface normals there (2 x 3).
ContactPair = tuple[np.ndarray, np.ndarray]
# A placed shape before it is a Primitive: dims, rotation, translation.
Placement = tuple[np.ndarray, np.ndarray, np.ndarray]
# Diameters a round section is gripped across, evenly spaced: a single view sees the pads of one
# nearly across its line of sight, and one of them clears a neighbour. 15 degrees apart: a can's
# silhouette is seen to 15-25 degrees short of its edge, so a pad 15 degrees off the edge (at 30
# apart) lies too far beyond the last point to be checked against it (pipeline.grasp_checks).
DIAMETERS = 12


@dataclass(frozen=True)
class InertiaFrame:
    """Centre of mass; axes as rows, major first (right-handed); the oriented bounding box."""

    mass_centre: np.ndarray
    axes: np.ndarray
    box_centre: np.ndarray
    box_size: np.ndarray


def inertia_frame(points: np.ndarray) -> InertiaFrame:
    """PCL's MomentOfInertiaEstimation: the covariance's eigenvectors as major/middle/minor axes
    and the bounding box in that frame."""
    centre = points.mean(axis=0)
    _, vectors = np.linalg.eigh(np.cov((points - centre).T) if len(points) > 1 else np.eye(3))
    axes = vectors[:, ::-1].T.copy()
    axes[2] = np.cross(axes[0], axes[1])
    local = (points - centre) @ axes.T
    low, high = local.min(axis=0), local.max(axis=0)
    return InertiaFrame(centre, axes, centre + ((low + high) / 2) @ axes, high - low)


class ShapeKind(ABC):
    """One kind of shape the generator draws. Subclasses set `name`; `label` is the class it is
    labelled as."""

    name: str = ""

    @property
    @abstractmethod
    def label(self) -> str:
        """The class name a shape of this kind is labelled with."""

    def tilt(self, attitude: str, dims, rng: np.random.Generator, spec) -> float:
        """The angle of the local z axis from the world's up in an attitude: standing upright,
        lying on its side, or tipped on an edge by an angle drawn from spec.tipped_deg."""
        if attitude == "standing":
            return 0.0
        if attitude == "tipped":
            return math.radians(rng.uniform(*spec.tipped_deg))
        return math.pi / 2


class Kind(ShapeKind):
    """A primitive kind, labelled as itself. Subclasses set `name` and implement the abstract
    methods."""

    @property
    def label(self) -> str:
        return self.name

    # --- the generator ---------------------------------------------------------------------
    @abstractmethod
    def make_unit_mesh(self):
        """An Open3D TriangleMesh with unit dims, and the shift that centres its bounding box."""

    @abstractmethod
    def sample_dims(self, rng: np.random.Generator, spec) -> np.ndarray:
        """Random full extents (x, y, z) from a `shapes.primitives.PrimitiveSpec`."""

    @abstractmethod
    def surface_distance(self, local: np.ndarray, dims: np.ndarray) -> np.ndarray:
        """Unsigned distance of local-frame points to the ideal (untessellated) surface."""

    # --- the pipeline: fitting, publishing, grasping -----------------------------------------
    @abstractmethod
    def first_guesses(self, points: np.ndarray, frame: InertiaFrame) -> list[Placement]:
        """Starting placements for a least-squares fit to `points`, read off their frame."""

    @abstractmethod
    def free_sizes(self, dims: np.ndarray) -> np.ndarray:
        """The sizes a fit adjusts (a cylinder's diameter and height, a sphere's diameter)."""

    @abstractmethod
    def dims_from_sizes(self, sizes: np.ndarray) -> np.ndarray:
        """The inverse of `free_sizes`."""

    def hug(self, primitive, points: np.ndarray):
        """The fitted primitive drawn in to where `points` say it ends, for a kind whose least
        squares leaves a hidden side free (a box's back face: no point pulls it in); others
        are kept as fitted."""
        return primitive

    @abstractmethod
    def parameters(self, primitive) -> dict:
        """The primitive in this kind's own terms (lists, metres; angles in degrees)."""

    @abstractmethod
    def contact_pairs(self, primitive, toward: np.ndarray, up: np.ndarray) -> list[ContactPair]:
        """Where a parallel-jaw gripper may close on the primitive, slid toward `toward` (the
        centre of mass in the local frame, held within the extent); `up` is a unit vector."""

    @functools.cached_property
    def unit_mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """Float vertices (V x 3) and uint32 triangles of the unit-dims mesh, centred on its
        bounding box, axis along z."""
        mesh, shift = self.make_unit_mesh()
        return np.asarray(mesh.vertices) + shift, np.asarray(mesh.triangles, dtype=np.uint32)


def log_uniform(rng: np.random.Generator, bounds) -> float:
    low, high = bounds
    return float(np.exp(rng.uniform(np.log(low), np.log(high))))


def inside_outside(q: np.ndarray) -> np.ndarray:
    """Unsigned distance from per-axis excesses q (N x k) of a convex extrusion's bounds."""
    outside = np.linalg.norm(np.maximum(q, 0), axis=1)
    inside = np.minimum(q.max(axis=1), 0)
    return np.abs(outside + inside)


def face_pair(primitive, toward: np.ndarray, axis: int) -> ContactPair:
    """The two faces of the bounding box across local `axis`, at the point nearest `toward`."""
    axes, half, centre = primitive.rotation.T, primitive.dims / 2, primitive.translation
    sides = np.outer([1, -1], axes[axis])
    across = sum(toward[j] * axes[j] for j in range(3) if j != axis)
    return centre + across + sides * half[axis], sides


def drop_steepest(pairs: list[ContactPair], up: np.ndarray) -> list[ContactPair]:
    """The pairs less the one closing most nearly along `up` (its jaws would press on the
    support)."""
    steepest = max(range(len(pairs)), key=lambda k: abs(pairs[k][1][0] @ up))
    return [pair for k, pair in enumerate(pairs) if k != steepest]


def diameters(centre, axis, radius, up, count: int = DIAMETERS) -> list[ContactPair]:
    """`count` diameters of the circle (centre, axis, radius), evenly spaced over half a turn from
    the most horizontal one."""
    axis = axis / np.linalg.norm(axis)
    first = np.cross(axis, up)
    if np.linalg.norm(first) < 1e-6:
        first = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    first /= np.linalg.norm(first)
    second = np.cross(axis, first)
    turns = np.pi * np.arange(count) / count
    directions = np.cos(turns)[:, None] * first + np.sin(turns)[:, None] * second
    return [(centre + np.outer([1, -1], d * radius), np.outer([1, -1], d)) for d in directions]


def axial_placements(frame: InertiaFrame) -> list[Placement]:
    """A solid of revolution along each of the three inertia axes (the major one for a long
    shape, the minor one for a flat disc), its width from the other two extents."""
    guesses = []
    for along in range(3):
        axis = frame.axes[along]
        across = [frame.axes[i] for i in range(3) if i != along]
        diameter = max(frame.box_size[i] for i in range(3) if i != along)
        rotation = np.stack([across[0], np.cross(axis, across[0]), axis], axis=1)
        dims = np.maximum([diameter, diameter, frame.box_size[along]], 1e-6)
        guesses.append((dims, rotation, frame.box_centre))
    return guesses


def revolution_dims(rng: np.random.Generator, size, aspect) -> np.ndarray:
    """A solid of revolution's dims: the largest extent drawn from `size`, height over diameter
    log-uniformly from `aspect`."""
    size = rng.uniform(*size)
    ratio = log_uniform(rng, aspect)
    diameter, height = (size, size * ratio) if ratio <= 1 else (size / ratio, size)
    return np.array([diameter, diameter, height])
