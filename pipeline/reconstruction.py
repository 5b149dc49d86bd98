"""Primitives fitted to the points of a classified part.

The first guess comes from the moment-of-inertia frame (PCL's MomentOfInertiaEstimation: the
centre of mass, the covariance's eigenvectors as major/middle/minor axes, the oriented bounding box
in that frame); least squares on the distance to the ideal surface then refines it (the thesis'
future work). Fits are `shapes.primitives.Primitive`s, so they share the generator's surface
distance and meshes.
"""

from dataclasses import dataclass

import numpy as np

from shapes import InputError
from shapes.primitives import Primitive
from shapes.voxelize import check_points


@dataclass(frozen=True)
class InertiaFrame:
    """Centre of mass; axes as rows, major first (right-handed); the oriented bounding box."""

    mass_centre: np.ndarray
    axes: np.ndarray
    box_centre: np.ndarray
    box_size: np.ndarray


@dataclass(frozen=True)
class Fit:
    primitive: Primitive
    residual: float  # RMS distance of the points to the fitted surface


def inertia_frame(points: np.ndarray) -> InertiaFrame:
    points = check_points(points)
    centre = points.mean(axis=0)
    _, vectors = np.linalg.eigh(np.cov((points - centre).T) if len(points) > 1
                                     else np.eye(3))
    axes = vectors[:, ::-1].T.copy()
    axes[2] = np.cross(axes[0], axes[1])
    local = (points - centre) @ axes.T
    low, high = local.min(axis=0), local.max(axis=0)
    return InertiaFrame(centre, axes, centre + ((low + high) / 2) @ axes, high - low)


def initial_fits(kind: str, points: np.ndarray) -> list[Primitive]:
    """Primitives of class `kind` read off the moment-of-inertia frame.

    A box is the oriented bounding box. A cylinder's or cone's axis is one of the three inertia
    axes (the major one for a long shape, the minor one for a flat disc): one guess per axis, its
    width from the other two extents. A cone's apex is at the end away from the centre of mass.
    """
    frame = inertia_frame(points)
    if kind == "cube":
        return [Primitive(kind, frame.box_size.copy(), frame.axes.T, frame.box_centre)]
    if kind == "sphere":
        return [_sphere(points)]
    if kind not in ("cylinder", "cone"):
        raise InputError(f"cannot fit class {kind!r}")
    guesses = []
    for along in range(3):
        axis = frame.axes[along]
        across = [frame.axes[i] for i in range(3) if i != along]
        diameter = max(frame.box_size[i] for i in range(3) if i != along)
        if kind == "cone" and np.mean((points - frame.box_centre) @ axis) > 0:
            axis = -axis
        rotation = np.stack([across[0], np.cross(axis, across[0]), axis], axis=1)
        dims = np.maximum([diameter, diameter, frame.box_size[along]], 1e-6)
        guesses.append(Primitive(kind, dims, rotation, frame.box_centre))
    return guesses


def fit_primitive(kind: str, points: np.ndarray, refine: bool = True) -> Fit:
    """The best primitive of class `kind` for `points`, and its RMS residual."""
    points = check_points(points)
    fits = []
    for guess in initial_fits(kind, points):
        primitive = _refine(guess, points) if refine and len(points) >= 10 else guess
        residual = float(np.sqrt(np.mean(primitive.surface_distance(points) ** 2)))
        fits.append(Fit(primitive, residual))
    return min(fits, key=lambda fit: fit.residual)


def _sphere(points: np.ndarray) -> Primitive:
    """Algebraic least-squares sphere: |p|^2 = 2 c.p + (r^2 - |c|^2)."""
    design = np.c_[2 * points, np.ones(len(points))]
    solution, *_ = np.linalg.lstsq(design, np.sum(points**2, axis=1), rcond=None)
    centre = solution[:3]
    radius = np.sqrt(max(solution[3] + centre @ centre, 1e-12))
    return Primitive("sphere", np.full(3, 2 * radius), np.eye(3), centre)


def _refine(primitive: Primitive, points: np.ndarray) -> Primitive:
    """Least squares on the surface distance over pose and size (robust to a few outliers)."""
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    kind, base = primitive.kind, primitive.rotation
    scale = float(primitive.dims.max())

    def unpack(params):
        rotation = Rotation.from_rotvec(params[3:6]).as_matrix() @ base
        dims = np.exp(params[6:]) * scale
        if kind in ("cylinder", "cone"):
            dims = np.array([dims[0], dims[0], dims[1]])
        elif kind == "sphere":
            dims = np.full(3, dims[0])
        return Primitive(kind, dims, rotation, primitive.translation + params[:3] * scale)

    sizes = {"cube": primitive.dims, "cylinder": primitive.dims[[0, 2]],
             "cone": primitive.dims[[0, 2]], "sphere": primitive.dims[:1]}[kind]
    start = np.r_[np.zeros(6), np.log(np.maximum(sizes, 1e-9) / scale)]
    result = least_squares(lambda p: unpack(p).surface_distance(points) / scale, start,
                           loss="soft_l1", f_scale=0.01, max_nfev=200)
    return unpack(result.x)


def parameters(primitive: Primitive) -> dict:
    """The primitive in its class's own terms (lists, metres; angles in degrees): a box's centre,
    axes (rows) and size; a cylinder's centre, axis, radius and length; a cone's apex, axis (from
    the apex to the base), height, base radius and half-angle; a sphere's centre and radius."""
    axes, dims, centre = primitive.rotation.T, primitive.dims, primitive.translation
    if primitive.kind == "cube":
        return {"centre": centre.tolist(), "axes": axes.tolist(), "size": dims.tolist()}
    if primitive.kind == "cylinder":
        return {"centre": centre.tolist(), "axis": axes[2].tolist(), "radius": dims[0] / 2,
                "length": dims[2]}
    if primitive.kind == "cone":
        return {"apex": (centre + axes[2] * dims[2] / 2).tolist(), "axis": (-axes[2]).tolist(),
                "height": dims[2], "radius": dims[0] / 2,
                "half_angle_deg": float(np.degrees(np.arctan2(dims[0] / 2, dims[2])))}
    return {"centre": centre.tolist(), "radius": dims[0] / 2}
