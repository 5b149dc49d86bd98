"""Spheres."""

import numpy as np

from shapes.kinds.base import Kind, diameters


class Sphere(Kind):
    name = "sphere"

    def make_unit_mesh(self):
        import open3d as o3d

        return o3d.geometry.TriangleMesh.create_sphere(0.5, resolution=24), 0.0

    def sample_dims(self, rng, spec):
        return np.full(3, rng.uniform(*spec.size))

    def tilt(self, attitude, dims, rng, spec):
        return 0.0  # every attitude of a sphere is the same

    def surface_distance(self, local, dims):
        return np.abs(np.linalg.norm(local, axis=1) - dims[0] / 2)

    def first_guesses(self, points, frame):
        """The algebraic least-squares sphere: |p|^2 = 2 c.p + (r^2 - |c|^2)."""
        design = np.c_[2 * points, np.ones(len(points))]
        solution, *_ = np.linalg.lstsq(design, np.sum(points**2, axis=1), rcond=None)
        centre = solution[:3]
        radius = np.sqrt(max(solution[3] + centre @ centre, 1e-12))
        return [(np.full(3, 2 * radius), np.eye(3), centre)]

    def free_sizes(self, dims):
        return dims[:1]

    def dims_from_sizes(self, sizes):
        return np.full(3, sizes[0])

    def parameters(self, primitive):
        """Centre and radius."""
        return {"centre": primitive.translation.tolist(), "radius": primitive.dims[0] / 2}

    def contact_pairs(self, primitive, toward, up):
        """Horizontal diameters (`diameters`)."""
        return diameters(primitive.translation, up, primitive.dims[0] / 2, up)
