"""The analytic grasp check of the grasping literature, on the true mesh: force closure and the
grasp line's distance to the centre of mass.

Two soft (or point) contacts with friction are force closure iff the line between them lies
inside both friction cones (Nguyen 1988): the angle between the line and each inward normal is at
most atan(mu). The contacts are where the grasp line meets the true mesh, with the mesh's face
normals there, not the ones the grasp was planned with; the closure is what the fingers get on
the real object. Numpy only: no MuJoCo needed.
"""

from dataclasses import dataclass

import numpy as np

from pipeline.grasping import Grasp
from shapes import InputError


@dataclass(frozen=True)
class ClosureCheck:
    """force_closure on the true mesh; com_distance: the grasp line's distance to the mesh's
    centre of mass (m); points and inward normals (2 x 3) where the line meets the mesh, None
    when it misses; cone_angles: each contact's angle (degrees) between line and inward normal."""

    force_closure: bool
    com_distance: float
    points: np.ndarray | None
    normals: np.ndarray | None
    cone_angles: tuple[float, float] | None


def force_closure(points, inward_normals, mu: float) -> bool:
    """Whether two contacts (2 x 3 points, 2 x 3 unit inward normals) with friction coefficient
    `mu` are force closure: the line between them inside both friction cones."""
    return _within_cones(cone_angles(points, inward_normals), mu)


def _within_cones(angles, mu: float) -> bool:
    return bool(max(angles) <= np.degrees(np.arctan(mu)) + 1e-9)


def cone_angles(points, inward_normals) -> tuple[float, float]:
    """Degrees between each contact's inward normal and the line toward the other contact."""
    points, normals = np.asarray(points, float), np.asarray(inward_normals, float)
    line = points[1] - points[0]
    length = np.linalg.norm(line)
    if length == 0:
        raise InputError("the two contacts must be distinct points")
    line /= length
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    cosines = np.clip([normals[0] @ line, -(normals[1] @ line)], -1, 1)
    return tuple(float(a) for a in np.degrees(np.arccos(cosines)))


def centre_of_mass(mesh) -> np.ndarray:
    """The centre of mass of a closed triangle mesh's solid (uniform density)."""
    vertices, triangles = mesh
    a, b, c = np.asarray(vertices, float)[np.asarray(triangles)].transpose(1, 0, 2)
    volumes = np.einsum("ij,ij->i", a, np.cross(b, c))  # 6 x signed tetrahedra to the origin
    return ((a + b + c) * volumes[:, None]).sum(axis=0) / (4 * volumes.sum())


def line_contacts(mesh, origin, direction):
    """Where the line `origin + t * direction` enters and leaves a convex mesh: points (2 x 3, in
    the order of t) and the outward face normals there, or None when it misses or only grazes
    it (enters and leaves at one point)."""
    vertices, triangles = mesh
    a, b, c = np.asarray(vertices, float)[np.asarray(triangles)].transpose(1, 0, 2)
    direction = np.asarray(direction, float) / np.linalg.norm(direction)
    # Möller-Trumbore, for every triangle at once.
    edge1, edge2 = b - a, c - a
    p = np.cross(direction, edge2)
    det = np.einsum("ij,ij->i", edge1, p)
    usable = np.abs(det) > 1e-12
    inverse = np.divide(1.0, det, out=np.zeros_like(det), where=usable)
    s = np.asarray(origin, float) - a
    u = np.einsum("ij,ij->i", s, p) * inverse
    q = np.cross(s, edge1)
    v = (q @ direction) * inverse
    t = np.einsum("ij,ij->i", edge2, q) * inverse
    hit = usable & (u >= 0) & (v >= 0) & (u + v <= 1)
    if not hit.any() or np.ptp(t[hit]) < 1e-6:  # metres
        return None
    which = np.flatnonzero(hit)[[np.argmin(t[hit]), np.argmax(t[hit])]]
    normals = np.cross(edge1[which], edge2[which])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    # Outward: against the line where it enters, along it where it leaves.
    normals *= (np.sign(normals @ direction) * np.array([-1.0, 1.0]))[:, None]
    return origin + t[which, None] * direction, normals


def check_grasp(grasp: Grasp, true_object, mu: float) -> ClosureCheck:
    """Force closure and centre-of-mass distance of `grasp` on `true_object` (anything with a
    world-frame `.mesh()`, e.g. `shapes.primitives.Primitive`) with friction coefficient `mu`."""
    mesh = true_object.mesh()
    points = np.asarray(grasp.points, float)
    line = points[1] - points[0]
    line /= np.linalg.norm(line)
    offset = centre_of_mass(mesh) - points[0]
    com_distance = float(np.linalg.norm(offset - (offset @ line) * line))
    contacts = line_contacts(mesh, points[0], line)
    if contacts is None:
        return ClosureCheck(False, com_distance, None, None, None)
    hits, outward = contacts
    angles = cone_angles(hits, -outward)
    return ClosureCheck(_within_cones(angles, mu), com_distance, hits, -outward, angles)
