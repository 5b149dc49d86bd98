"""Cylinders: the axis along local z."""

import numpy as np

from shapes.kinds.base import (
    Kind,
    axial_placements,
    diameters,
    drop_steepest,
    face_pair,
    inside_outside,
    revolution_dims,
)


class Cylinder(Kind):
    name = "cylinder"

    def make_unit_mesh(self):
        import open3d as o3d

        return o3d.geometry.TriangleMesh.create_cylinder(0.5, 1.0, resolution=48, split=1), 0.0

    def sample_dims(self, rng, spec):
        return revolution_dims(rng, spec.size, spec.cylinder_aspect)

    def surface_distance(self, local, dims):
        radius, half = dims[0] / 2, dims[2] / 2
        return inside_outside(np.stack([np.hypot(local[:, 0], local[:, 1]) - radius,
                                        np.abs(local[:, 2]) - half], 1))

    def first_guesses(self, points, frame):
        return axial_placements(frame)

    def free_sizes(self, dims):
        return dims[[0, 2]]

    def dims_from_sizes(self, sizes):
        return np.array([sizes[0], sizes[0], sizes[1]])

    def parameters(self, primitive):
        """Centre, axis, radius and length."""
        return {"centre": primitive.translation.tolist(),
                "axis": primitive.rotation[:, 2].tolist(), "radius": primitive.dims[0] / 2,
                "length": primitive.dims[2]}

    def contact_pairs(self, primitive, toward, up):
        """Across the two ends, or across diameters at the height of `toward` (`diameters`);
        the pair closing most nearly along "up" is dropped."""
        axis = primitive.rotation[:, 2]
        level = primitive.translation + toward[2] * axis
        return drop_steepest([face_pair(primitive, toward, 2),
                              *diameters(level, axis, primitive.dims[0] / 2, up)], up)
