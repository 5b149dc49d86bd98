"""Boxes of any proportions, from cubes to flat and long boxes (the class `cube`)."""

import numpy as np

from shapes.kinds.base import Kind, drop_steepest, face_pair, inside_outside, log_uniform


class Cube(Kind):
    name = "cube"

    def make_unit_mesh(self):
        import open3d as o3d

        return o3d.geometry.TriangleMesh.create_box(1.0, 1.0, 1.0), -0.5

    def sample_dims(self, rng, spec):
        """An exact cube with spec.cube_probability; else two sides shorter than the longest by
        ratios drawn log-uniformly from spec.box_aspect, in a random order."""
        size = rng.uniform(*spec.size)
        if rng.random() < spec.cube_probability:
            return np.full(3, size)
        sides = [1.0, log_uniform(rng, spec.box_aspect), log_uniform(rng, spec.box_aspect)]
        return size * rng.permutation(np.array(sides))

    def surface_distance(self, local, dims):
        return inside_outside(np.abs(local) - dims / 2)

    def first_guesses(self, points, frame):
        """The oriented bounding box of the inertia frame."""
        return [(frame.box_size.copy(), frame.axes.T, frame.box_centre)]

    def free_sizes(self, dims):
        return dims

    def dims_from_sizes(self, sizes):
        return sizes

    def hug(self, primitive, points):
        """Each face that no point reaches moved in to the points' extent along its axis: one
        view sees at most three faces, and the fit's surface distance is as small with the
        others anywhere beyond the points. A face with points keeps its place (noise puts
        points on both sides of it)."""
        local = primitive.to_local(points)
        half = primitive.dims / 2
        low, high = np.maximum(-half, local.min(axis=0)), np.minimum(half, local.max(axis=0))
        centre = primitive.translation + primitive.rotation @ ((low + high) / 2)
        return type(primitive)(primitive.kind, high - low, primitive.rotation, centre)

    def parameters(self, primitive):
        """Centre, axes (rows) and size along each."""
        return {"centre": primitive.translation.tolist(), "axes": primitive.rotation.T.tolist(),
                "size": primitive.dims.tolist()}

    def contact_pairs(self, primitive, toward, up):
        """Two pairs of opposite faces: the pair across "up" is dropped."""
        return drop_steepest([face_pair(primitive, toward, axis) for axis in range(3)], up)
