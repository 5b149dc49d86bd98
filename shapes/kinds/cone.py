"""Cones: the apex at local z = +height/2, the base disc at -height/2."""

import math

import numpy as np

from shapes.kinds.base import Kind, axial_placements, diameters, revolution_dims

SLANT_LEVELS = (0.15, 0.3, 0.45)  # fractions of the height where the flank is gripped


class Cone(Kind):
    name = "cone"

    def make_unit_mesh(self):
        import open3d as o3d

        mesh = o3d.geometry.TriangleMesh.create_cone(0.5, 1.0, resolution=48, split=1)
        return mesh, np.array([0.0, 0.0, -0.5])

    def sample_dims(self, rng, spec):
        return revolution_dims(rng, spec.size, spec.cone_aspect)

    def tilt(self, attitude, dims, rng, spec):
        if attitude == "lying":
            # On its side a cone rests on a generator line: the apex dips by the half-angle.
            return math.pi / 2 + math.atan2(dims[0] / 2, dims[2])
        return super().tilt(attitude, dims, rng, spec)

    def surface_distance(self, local, dims):
        radius, height = dims[0] / 2, dims[2]
        rho = np.hypot(local[:, 0], local[:, 1])
        z = local[:, 2] + height / 2  # 0 at the base, height at the apex
        # Distance to the lateral segment from (radius, 0) to (0, height) in the (rho, z) plane.
        seg = np.array([-radius, height])
        t = np.clip(((rho - radius) * seg[0] + z * seg[1]) / (seg @ seg), 0, 1)
        lateral = np.hypot(rho - (radius + t * seg[0]), z - t * seg[1])
        base = np.hypot(np.maximum(rho - radius, 0), z)
        return np.minimum(lateral, base)

    def first_guesses(self, points, frame):
        """Along each inertia axis, the apex at either end: in a partial view the centre of mass
        does not tell which end it is."""
        return [(dims, rotation * [1, sign, sign], centre)
                for dims, rotation, centre in axial_placements(frame) for sign in (1, -1)]

    def free_sizes(self, dims):
        return dims[[0, 2]]

    def dims_from_sizes(self, sizes):
        return np.array([sizes[0], sizes[0], sizes[1]])

    def parameters(self, primitive):
        """Apex, axis (from the apex to the base), height, base radius and half-angle."""
        axis, dims = primitive.rotation[:, 2], primitive.dims
        return {"apex": (primitive.translation + axis * dims[2] / 2).tolist(),
                "axis": (-axis).tolist(), "height": dims[2], "radius": dims[0] / 2,
                "half_angle_deg": float(np.degrees(np.arctan2(dims[0] / 2, dims[2])))}

    def contact_pairs(self, primitive, toward, up):
        """Diameters (`diameters`) of the flank at each of SLANT_LEVELS of the height, with the
        flank's normals (tilted toward the apex by the half-angle: only a cone slender enough for
        the friction cone can be held across it). Above the base, so that the pads clear a support
        it stands on."""
        axis = primitive.rotation[:, 2]
        radius, height = primitive.dims[0] / 2, primitive.dims[2]
        base = primitive.translation - axis * height / 2
        half_angle = math.atan2(radius, height)
        pairs = []
        for level in SLANT_LEVELS:
            for points, radial in diameters(base + axis * level * height, axis,
                                            radius * (1 - level), up):
                normals = radial * math.cos(half_angle) + axis * math.sin(half_angle)
                pairs.append((points, normals))
        return pairs
