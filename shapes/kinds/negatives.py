"""Negative families: shapes that are none of the four classes, all labelled `other`.

Each family builds a mesh from random parameters, so unlike a primitive its geometry is not a unit
mesh scaled by dims: `NegativeKind.local_mesh` gives a new one per shape, centred on its bounding
box, its largest extent drawn from the primitives' size range. A family's axis of symmetry, if it
has one, is local z, so the attitudes (standing, lying, tipped) mean what they mean for a cylinder.

Every family names its `trait`, the geometric fact that tells it apart from the four primitives
(TRAITS); tests/shapes/test_negatives.py checks each family has it and the primitives do not.
"""

import math
from abc import abstractmethod

import numpy as np

from shapes.kinds.base import ShapeKind

OTHER = "other"
TRAITS = {
    "hole": "a line through its centre misses it (a ring)",
    "open": "a cavity open to one side: a line through its centre meets it only past the centre",
    "concave": "far from convex: its volume well below its convex hull's",
    "bumpy": "round, but its radius about its best-fit sphere varies by 15 % or more",
    "slanted": "planar faces meeting at angles no box has",
    "thin": "thinner than any box or cylinder the primitives' ranges give",
    "cut": "a flat face, a twentieth of its surface or more, oblique to each of its axes",
}
SEGMENTS = 48  # around a circle, as the primitives' meshes have
OBLIQUE_DEG = 20.0  # a cut's least angle to each of the primitive's axes


class NegativeKind(ShapeKind):
    """A negative family. Subclasses set `name` and `trait` (a key of TRAITS) and implement
    `build`."""

    label = OTHER
    trait: str = ""

    @abstractmethod
    def build(self, rng: np.random.Generator, spec):
        """A random closed Open3D TriangleMesh of the family, at any scale and position; spec (a
        PrimitiveSpec) is what the families made of primitives draw them from."""

    def local_mesh(self, rng: np.random.Generator, spec) -> tuple[np.ndarray, np.ndarray]:
        """Float vertices (V x 3) and uint32 triangles of a random shape of the family, centred on
        its bounding box, its largest extent drawn uniformly from spec.size (a PrimitiveSpec)."""
        size = rng.uniform(*spec.size)
        mesh = self.build(rng, spec)
        vertices = np.asarray(mesh.vertices)
        low, high = vertices.min(axis=0), vertices.max(axis=0)
        vertices = (vertices - (low + high) / 2) * (size / (high - low).max())
        return vertices, np.asarray(mesh.triangles, dtype=np.uint32)


class Torus(NegativeKind):
    """A ring: the tube's radius 15-45 % of the ring's, so the hole is at least as wide as the
    tube."""

    name = "torus"
    trait = "hole"

    def build(self, rng, spec):
        import open3d as o3d

        return o3d.geometry.TriangleMesh.create_torus(
            1.0, rng.uniform(0.15, 0.45), radial_resolution=SEGMENTS, tubular_resolution=16)


class Bowl(NegativeKind):
    """A spherical cap of shell, from a shallow dish to a hemisphere, open at the top."""

    name = "bowl"
    trait = "open"

    def build(self, rng, spec):
        # The rim's angle from the bottom, seen from the sphere's centre.
        opening = math.radians(rng.uniform(55.0, 90.0))
        inner = 1.0 - rng.uniform(0.04, 0.1)
        outer_arc = [(math.sin(a), 1.0 - math.cos(a)) for a in np.linspace(0, opening, 13)]
        inner_arc = [(inner * math.sin(a), 1.0 - inner * math.cos(a))
                     for a in np.linspace(opening, 0, 13)]
        return lathe(outer_arc + inner_arc)


class Cup(NegativeKind):
    """A cylindrical shell with a bottom, open at the top: height 0.4-1.5 diameters."""

    name = "cup"
    trait = "open"

    def build(self, rng, spec):
        height = 2.0 * rng.uniform(0.4, 1.5)
        wall = rng.uniform(0.04, 0.1)
        return lathe([(0.0, 0.0), (1.0, 0.0), (1.0, height), (1.0 - wall, height),
                      (1.0 - wall, wall), (0.0, wall)])


class LBracket(NegativeKind):
    """Two plates glued edge to face in an L: a base and an upright at one end of it."""

    name = "l_bracket"
    trait = "concave"

    def build(self, rng, spec):
        width, thickness, height = bracket_sizes(rng)
        return box((1.0, width, thickness)) + box((thickness, width, height - thickness),
                                                 (0.0, 0.0, thickness))


class TBracket(NegativeKind):
    """An upside-down T: a base plate with an upright glued along its middle."""

    name = "t_bracket"
    trait = "concave"

    def build(self, rng, spec):
        width, thickness, height = bracket_sizes(rng)
        return box((1.0, width, thickness)) + box((thickness, width, height - thickness),
                                                 ((1.0 - thickness) / 2, 0.0, thickness))


class Wedge(NegativeKind):
    """A triangular prism: its cross-section's slope rises 17-67 degrees from the base."""

    name = "wedge"
    trait = "slanted"

    def build(self, rng, spec):
        apex, height, width = rng.uniform(0.0, 0.5), rng.uniform(0.3, 1.2), rng.uniform(0.3, 1.0)
        section = [(0.0, 0.0), (1.0, 0.0), (apex, height)]
        return convex([(x, y, z) for x, z in section for y in (0.0, width)])


class Pyramid(NegativeKind):
    """A square pyramid, its faces 39-72 degrees from the base."""

    name = "pyramid"
    trait = "slanted"

    def build(self, rng, spec):
        base = [(x, y, 0.0) for x in (-0.5, 0.5) for y in (-0.5, 0.5)]
        return convex([*base, (0.0, 0.0, rng.uniform(0.4, 1.5))])


class Tetrahedron(NegativeKind):
    """A regular tetrahedron stretched along each axis by 0.6-1."""

    name = "tetrahedron"
    trait = "slanted"

    def build(self, rng, spec):
        corners = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
        return convex(corners * rng.uniform(0.6, 1.0, 3))


class Blob(NegativeKind):
    """A sphere displaced along its radius by a few random low-frequency waves: the radius about
    its centre varies by 25-45 % of its mean."""

    name = "blob"
    trait = "bumpy"

    def build(self, rng, spec):
        import open3d as o3d

        mesh = o3d.geometry.TriangleMesh.create_sphere(1.0, resolution=24)
        directions = np.asarray(mesh.vertices)
        waves = rng.normal(size=(4, 3))
        waves /= np.linalg.norm(waves, axis=1, keepdims=True)
        noise = sum(rng.normal() * np.sin(rng.uniform(1.5, 3.5) * (directions @ wave)
                                          + rng.uniform(0, 2 * math.pi)) for wave in waves)
        # Its part linear in the direction only moves the centre: without it, no sphere fits.
        noise -= directions @ np.linalg.lstsq(directions, noise, rcond=None)[0]
        radius = 1.0 + rng.uniform(0.25, 0.45) * (noise - noise.mean()) / np.ptp(noise)
        mesh.vertices = o3d.utility.Vector3dVector(directions * radius[:, None])
        return mesh


class Fragment(NegativeKind):
    """A thin plate with an irregular outline (5-9 corners), 3-10 % as thick as it is wide."""

    name = "fragment"
    trait = "thin"

    def build(self, rng, spec):
        corners = int(rng.integers(5, 10))
        angles = (np.arange(corners) + rng.uniform(-0.3, 0.3, corners)) * 2 * math.pi / corners
        outline = rng.uniform(0.5, 1.0, (corners, 1)) * np.stack([np.cos(angles),
                                                                  np.sin(angles)], 1)
        thickness = rng.uniform(0.03, 0.1) * np.ptp(outline, axis=0).max()
        return extrude(outline, thickness)


class BoxCylinder(NegativeKind):
    """A box with a cylinder standing on its top face."""

    name = "box_cylinder"
    trait = "concave"

    def build(self, rng, spec):
        import open3d as o3d

        depth, height = rng.uniform(0.5, 1.0), rng.uniform(0.2, 0.6)
        radius = rng.uniform(0.15, 0.3) * depth
        length = rng.uniform(0.5, 1.2)
        spot = rng.uniform([radius, radius], [1.0 - radius, depth - radius])
        cylinder = o3d.geometry.TriangleMesh.create_cylinder(radius, length, SEGMENTS)
        cylinder.translate((*spot, height + length / 2))
        return box((1.0, depth, height)) + cylinder


class SpherePair(NegativeKind):
    """Two spheres touching, the smaller's radius 50-100 % of the larger's."""

    name = "sphere_pair"
    trait = "concave"

    def build(self, rng, spec):
        import open3d as o3d

        small = rng.uniform(0.5, 1.0)
        second = o3d.geometry.TriangleMesh.create_sphere(small, resolution=24)
        second.translate((1.0 + small, 0.0, 0.0))
        return o3d.geometry.TriangleMesh.create_sphere(1.0, resolution=24) + second


class Tray(NegativeKind):
    """A box's shell with a floor, open at the top: walls 4-10 % of its length thick, 0.2-1
    lengths high."""

    name = "tray"
    trait = "open"

    def build(self, rng, spec):
        depth, height = rng.uniform(0.4, 1.0), rng.uniform(0.2, 1.0)
        wall = rng.uniform(0.04, 0.1)
        rise = height - wall
        return (box((1.0, depth, wall))
                + box((1.0, wall, rise), (0.0, 0.0, wall))
                + box((1.0, wall, rise), (0.0, depth - wall, wall))
                + box((wall, depth - 2 * wall, rise), (0.0, wall, wall))
                + box((wall, depth - 2 * wall, rise), (1.0 - wall, wall, wall)))


class Tube(NegativeKind):
    """A pipe open at both ends: 0.6-2.5 diameters long, its wall 8-25 % of its radius."""

    name = "tube"
    trait = "hole"

    def build(self, rng, spec):
        inner, length = 1.0 - rng.uniform(0.08, 0.25), 2.0 * rng.uniform(0.6, 2.5)
        return sweep([(inner, 0.0), (1.0, 0.0), (1.0, length), (inner, length)])


class StarPrism(NegativeKind):
    """A star of 4-7 points extruded 0.3-1.2 of its width: its notches reach in to 35-60 % of
    its points' radius."""

    name = "star_prism"
    trait = "concave"

    def build(self, rng, spec):
        points = int(rng.integers(4, 8))
        angles = np.arange(2 * points) * math.pi / points
        radii = np.where(np.arange(2 * points) % 2 == 0, 1.0, rng.uniform(0.35, 0.6))
        outline = radii[:, None] * np.stack([np.cos(angles), np.sin(angles)], 1)
        return extrude(outline, 2.0 * rng.uniform(0.3, 1.2))


class Dumbbell(NegativeKind):
    """Two blocks (each a box or a disc, 0.2-0.5 of its width thick) joined along z by a rod
    10-30 % as wide as they are and 0.5-1.5 of their width long."""

    name = "dumbbell"
    trait = "concave"

    def build(self, rng, spec):
        import open3d as o3d

        thickness = rng.uniform(0.2, 0.5, 2)
        rod = rng.uniform(0.5, 1.5)
        radius = rng.uniform(0.05, 0.15)
        rod_mesh = o3d.geometry.TriangleMesh.create_cylinder(radius, rod, SEGMENTS)
        mesh = rod_mesh.translate((0.0, 0.0, thickness[0] + rod / 2))
        for bottom, height in ((0.0, thickness[0]), (thickness[0] + rod, thickness[1])):
            if rng.random() < 0.5:
                block = box((1.0, 1.0, height), (-0.5, -0.5, bottom))
            else:
                block = o3d.geometry.TriangleMesh.create_cylinder(0.5, height, SEGMENTS)
                block.translate((0.0, 0.0, bottom + height / 2))
            mesh += block
        return mesh


class Glued(NegativeKind):
    """Any two of the four primitives, each drawn as the generator draws them: the second 60-100 %
    of the first's size, in any attitude, set against the first's surface in a random direction
    and sunk into it by up to a tenth of its own reach. Redrawn until the two fill less than 75 %
    of their convex hull: a view of the pair then shows both (a small box flat on a large one, or
    a small ball half sunk into it, is seen as one primitive)."""

    name = "glued"
    trait = "concave"

    def build(self, rng, spec):
        from scipy.spatial import ConvexHull
        from scipy.spatial.transform import Rotation

        while True:
            first_vertices, first_triangles = primitive_solid(rng, spec, 1.0)
            second_vertices, second_triangles = primitive_solid(rng, spec, rng.uniform(0.6, 1.0))
            second_vertices = second_vertices @ Rotation.random(random_state=rng).as_matrix().T
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            distance = (reach(first_vertices, direction)
                        + rng.uniform(0.9, 1.0) * reach(second_vertices, -direction))
            vertices = np.concatenate([first_vertices, second_vertices + distance * direction])
            triangles = np.concatenate([first_triangles, second_triangles + len(first_vertices)])
            if volume(vertices, triangles) < 0.75 * ConvexHull(vertices).volume:
                return mesh_of(vertices, triangles)


class Sliced(NegativeKind):
    """One of the four primitives, drawn as the generator draws it, cut by one or two planes each
    20 degrees or more from every one of its axes and taking away 35-60 % of its extent across
    the plane. Redrawn until a cut face is 15 % of the surface or more: a shallow cut is seen as
    the primitive from most sides."""

    name = "sliced"
    trait = "cut"

    def build(self, rng, spec):
        while True:
            vertices, triangles = primitive_solid(rng, spec, 1.0)
            normals = [oblique_direction(rng) for _ in range(int(rng.integers(1, 3)))]
            for normal in normals:
                mesh = convex(slice_off(vertices, triangles, normal, rng.uniform(0.35, 0.6)))
                vertices, triangles = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
            if max(face_fraction(mesh, normal) for normal in normals) >= 0.15:
                return mesh


class Shell(NegativeKind):
    """One of the four primitives, drawn as the generator draws it, hollowed and cut open across
    one of its axes (turned to local z, the opening up when it stands), 10-50 % of its extent
    along it taken away: a bowl, a cup, a trough, a tray, a funnel. The cavity is the solid shrunk
    to 80-92 % about the middle of the opening, so the wall thickens away from the rim. Redrawn
    until a vertical line through the middle of its bounding box passes through the mouth and
    down into the cavity past that middle (a cone cut along its side near the apex is open only
    beside its middle)."""

    name = "shell"
    trait = "open"

    def build(self, rng, spec):
        from scipy.spatial import ConvexHull

        while True:
            vertices, triangles = primitive_solid(rng, spec, 1.0)
            vertices = (np.roll(vertices, int(rng.integers(3)), axis=1)
                        * [1.0, 1.0, rng.choice([-1, 1])])
            solid = convex(slice_off(vertices, triangles, np.eye(3)[2], rng.uniform(0.1, 0.5)))
            vertices, triangles = np.asarray(solid.vertices), np.asarray(solid.triangles)
            opening = (vertices[triangles][..., 2] > vertices[:, 2].max() - 1e-9).all(axis=1)
            rim = vertices[np.unique(triangles[opening])]
            middle = rim.mean(axis=0)
            inner = middle + rng.uniform(0.8, 0.92) * (vertices - middle)
            centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
            bottom, top = vertical_span(ConvexHull(inner), centre[:2])
            if bottom < centre[2] and top > middle[2] - 1e-9:
                return mesh_of(np.concatenate([vertices, inner]),
                               rim_and_walls(triangles[~opening], len(vertices)))


FAMILIES = (Torus, Bowl, Cup, LBracket, TBracket, Wedge, Pyramid, Tetrahedron, Blob, Fragment,
            BoxCylinder, SpherePair, Tray, Tube, StarPrism, Dumbbell, Glued, Sliced, Shell)
# The families `other` is drawn from (by name) unless a recipe names its own: all but the three
# made of the primitives themselves. Gates trained with them as well rejected fewer of the
# families held out of them, and hardly more of these three (docs/open_set.md, session 25): many
# views of two primitives glued, of one cut or hollowed, are views of a primitive. Left out of
# training, they are the hardest held-out families the open-set benchmark measures every
# checkpoint on.
DEFAULT_NEGATIVES = tuple(family.name for family in FAMILIES
                          if family not in (Glued, Sliced, Shell))


def bracket_sizes(rng) -> tuple[float, float, float]:
    """A bracket's width (along its fold), plate thickness and height, its base 1 long."""
    return rng.uniform(0.3, 1.0), rng.uniform(0.08, 0.2), rng.uniform(0.5, 1.0)


def box(size, corner=(0.0, 0.0, 0.0)):
    import open3d as o3d

    return o3d.geometry.TriangleMesh.create_box(*size).translate(corner)


def lathe(profile):
    """The solid swept by a profile of (radius, z) points turned about the z axis. The profile
    runs from a point on the axis to another one; they become the mesh's poles."""
    rings = np.array(profile[1:-1], dtype=float)
    angles = np.linspace(0, 2 * math.pi, SEGMENTS, endpoint=False)
    around = np.stack([np.cos(angles), np.sin(angles)], 1)
    ring_vertices = np.concatenate([np.c_[r * around, np.full(SEGMENTS, z)] for r, z in rings])
    poles = np.array([[0.0, 0.0, profile[0][1]], [0.0, 0.0, profile[-1][1]]])
    vertices = np.concatenate([poles, ring_vertices])
    step = np.arange(SEGMENTS)
    turn = (step + 1) % SEGMENTS

    def ring(k):
        return 2 + k * SEGMENTS

    triangles = [np.stack([np.zeros(SEGMENTS, int), ring(0) + turn, ring(0) + step], 1),
                 np.stack([np.ones(SEGMENTS, int), ring(len(rings) - 1) + step,
                           ring(len(rings) - 1) + turn], 1)]
    for k in range(len(rings) - 1):
        triangles += band(ring(k), ring(k + 1))
    return outward(vertices, np.concatenate(triangles))


def sweep(profile):
    """The solid swept by a closed profile of (radius, z) points, all off the axis, turned about
    the z axis (a ring's or a pipe's section)."""
    angles = np.linspace(0, 2 * math.pi, SEGMENTS, endpoint=False)
    around = np.stack([np.cos(angles), np.sin(angles)], 1)
    vertices = np.concatenate([np.c_[r * around, np.full(SEGMENTS, z)] for r, z in profile])
    triangles = [triangle for k in range(len(profile))
                 for triangle in band(k * SEGMENTS, (k + 1) % len(profile) * SEGMENTS)]
    return outward(vertices, np.concatenate(triangles))


def band(here: int, there: int) -> list[np.ndarray]:
    """The triangles joining two rings of SEGMENTS vertices, starting at indices `here` and
    `there`."""
    step = np.arange(SEGMENTS)
    turn = (step + 1) % SEGMENTS
    return [np.stack([here + step, here + turn, there + turn], 1),
            np.stack([here + step, there + turn, there + step], 1)]


def extrude(outline, thickness):
    """A plate: a polygon (N x 2, star-shaped about the origin) extruded along z."""
    count = len(outline)
    vertices = np.concatenate([[[0.0, 0.0, 0.0], [0.0, 0.0, thickness]],
                               np.c_[outline, np.zeros(count)],
                               np.c_[outline, np.full(count, thickness)]])
    step = np.arange(count)
    turn = (step + 1) % count
    bottom, top = 2 + step, 2 + count + step
    bottom_next, top_next = 2 + turn, 2 + count + turn
    triangles = np.concatenate([
        np.stack([np.zeros(count, int), bottom_next, bottom], 1),
        np.stack([np.ones(count, int), top, top_next], 1),
        np.stack([bottom, bottom_next, top_next], 1),
        np.stack([bottom, top_next, top], 1)])
    return outward(vertices, triangles)


def convex(points):
    """The convex hull of `points` as a mesh."""
    from scipy.spatial import ConvexHull

    points = np.asarray(points, dtype=float)
    hull = ConvexHull(points)
    triangles = hull.simplices.copy()
    # qhull does not order a facet's corners: turn each so its normal points away from the centre.
    corners = points[triangles]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    inward = np.einsum("ij,ij->i", normals, corners[:, 0] - points.mean(axis=0)) < 0
    triangles[inward] = triangles[inward][:, ::-1]
    return mesh_of(points, triangles)


def primitive_solid(rng, spec, size: float) -> tuple[np.ndarray, np.ndarray]:
    """A random one of the four primitives, its dims drawn from spec and scaled so its largest
    extent is `size`: vertices centred on its bounding box and triangles."""
    from shapes.kinds import KINDS  # the registry imports this module

    kind = list(KINDS.values())[rng.integers(len(KINDS))]
    dims = kind.sample_dims(rng, spec)
    vertices, triangles = kind.unit_mesh
    return vertices * dims * (size / dims.max()), triangles.astype(np.int64)


def reach(vertices, direction) -> float:
    """How far the convex hull of `vertices` reaches from the origin (inside it) along a unit
    direction."""
    from scipy.spatial import ConvexHull

    equations = ConvexHull(vertices).equations  # rows (n, c): n . x + c <= 0 inside
    facing = equations[:, :3] @ direction
    return float(np.min(-equations[facing > 0, 3] / facing[facing > 0]))


def oblique_direction(rng) -> np.ndarray:
    """A random unit vector OBLIQUE_DEG or more from each axis, both ways."""
    while True:
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        if np.abs(direction).max() <= math.cos(math.radians(OBLIQUE_DEG)):
            return direction


def slice_off(vertices, triangles, normal, fraction) -> np.ndarray:
    """The points whose convex hull is the convex solid (vertices, triangles) cut by a plane
    across `normal` that takes away `fraction` of its extent along it: the vertices kept and
    where the edges cross the plane."""
    height = vertices @ normal
    level = height.max() - fraction * np.ptp(height)
    edges = triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    low, high = height[edges[:, 0]], height[edges[:, 1]]
    crossing = (low - level) * (high - level) < 0
    start, end = vertices[edges[crossing, 0]], vertices[edges[crossing, 1]]
    along = (level - low[crossing]) / (high[crossing] - low[crossing])
    return np.concatenate([vertices[height <= level], start + along[:, None] * (end - start)])


def face_fraction(mesh, normal) -> float:
    """The share of a mesh's surface facing along a unit normal (within a degree)."""
    vertices, triangles = np.asarray(mesh.vertices), np.asarray(mesh.triangles)
    corners = vertices[triangles]
    areas = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    size = np.linalg.norm(areas, axis=1)
    facing = areas @ normal > math.cos(math.radians(1.0)) * size
    return float(size[facing].sum() / size.sum())


def vertical_span(hull, xy) -> tuple[float, float]:
    """Where the vertical line through `xy` enters and leaves a convex hull (a scipy
    ConvexHull): its lowest and highest z inside it (bottom > top: it misses)."""
    normals, offsets = hull.equations[:, :3], hull.equations[:, 3]  # n . x + c <= 0 inside
    up, down = normals[:, 2] > 1e-12, normals[:, 2] < -1e-12
    bound = [-(normals[k, :2] @ xy + offsets[k]) / normals[k, 2] for k in (down, up)]
    return float(bound[0].max()), float(bound[1].min())


def rim_and_walls(walls, count: int) -> np.ndarray:
    """The triangles of a hollow shell open where an outer surface (`walls`, a closed surface's
    triangles less those of its opening, outward) has its boundary: the walls, the same walls
    turned inward on the cavity's vertices (`count` further on) and a rim joining the two along
    the opening's edge."""
    edges = walls[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    # An edge of the opening is walked one way only by the walls.
    walked = {tuple(edge) for edge in edges.tolist()}
    boundary = np.array([e for e in edges.tolist() if (e[1], e[0]) not in walked]).reshape(-1, 2)
    start, end = boundary[:, 0], boundary[:, 1]
    rim = np.concatenate([np.stack([end, start, start + count], 1),
                          np.stack([end, start + count, end + count], 1)])
    return np.concatenate([walls, walls[:, ::-1] + count, rim])


def volume(vertices, triangles) -> float:
    """The signed volume a closed surface encloses (positive when its normals point outward;
    overlapping parts count twice)."""
    corners = vertices[triangles]
    return float(np.einsum("ij,ij->i", corners[:, 0],
                           np.cross(corners[:, 1], corners[:, 2])).sum() / 6)


def outward(vertices, triangles):
    """A mesh of a closed surface, its triangles turned so their normals point outward (a
    positive enclosed volume)."""
    return mesh_of(vertices, triangles if volume(vertices, triangles) > 0 else triangles[:, ::-1])


def mesh_of(vertices, triangles):
    import open3d as o3d

    return o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.asarray(vertices, float)),
                                     o3d.utility.Vector3iVector(np.asarray(triangles, np.int32)))
