"""Primitives fitted to points: the pipeline's reconstruction of a classified part, the
geometric baseline's four fits (pipeline.geometric) and an open-set rejector's check that a grid
is the shape it is called (`grid_residual`, model.openset's `fit` score).

The first guess comes from the moment-of-inertia frame (`shapes.kinds.base.inertia_frame`, after
PCL's MomentOfInertiaEstimation), one or more per kind; least squares on the distance to the ideal
surface then refines pose and the kind's free sizes (the thesis' future work), and the kind draws
in what the points leave free (`Kind.hug`: a box's hidden faces). Fits are
`shapes.primitives.Primitive`s, so they share the generator's surface distance and meshes.
"""

from dataclasses import dataclass

import numpy as np

from shapes.kinds import get_kind
from shapes.kinds.base import inertia_frame
from shapes.pointsets import voxel_centres
from shapes.primitives import Primitive
from shapes.voxelize import check_points

MAX_GROWTH = 5.0  # a refined size over the first guess's largest extent, at most
# A grid's fit: enough of its voxels, few enough evaluations, that one costs about 0.1 s.
GRID_POINTS, GRID_MAX_NFEV = 200, 25


@dataclass(frozen=True)
class Fit:
    primitive: Primitive
    residual: float  # RMS distance of the points to the fitted surface


def initial_fits(kind: str, points: np.ndarray) -> list[Primitive]:
    """Primitives of class `kind` read off the moment-of-inertia frame (each kind's
    `first_guesses`)."""
    points = check_points(points)
    placements = get_kind(kind).first_guesses(points, inertia_frame(points))
    return [Primitive(kind, *placement) for placement in placements]


def fit_primitive(kind: str, points: np.ndarray, refine: bool = True,
                  max_nfev: int = 200) -> Fit:
    """The best primitive of class `kind` for `points`, and its RMS residual; `max_nfev` bounds
    the least-squares evaluations per first guess."""
    points = check_points(points)
    fits = []
    for guess in initial_fits(kind, points):
        primitive = (guess.shape.hug(_refine(guess, points, max_nfev), points)
                     if refine and len(points) >= 10 else guess)
        residual = float(np.sqrt(np.mean(primitive.surface_distance(points) ** 2)))
        fits.append(Fit(primitive, residual))
    return min(fits, key=lambda fit: fit.residual)


def _refine(primitive: Primitive, points: np.ndarray, max_nfev: int) -> Primitive:
    """Least squares on the surface distance over pose and size (robust to a few outliers), each
    size at most MAX_GROWTH times the first guess's largest: the points of a part bound what they
    can tell, and a cone fitted to a can's side would otherwise move its apex kilometres away."""
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    shape, base = primitive.shape, primitive.rotation
    scale = float(primitive.dims.max())

    def unpack(params):
        rotation = Rotation.from_rotvec(params[3:6]).as_matrix() @ base
        dims = shape.dims_from_sizes(np.exp(params[6:]) * scale)
        return Primitive(primitive.kind, dims, rotation, primitive.translation + params[:3] * scale)

    sizes = shape.free_sizes(primitive.dims)
    start = np.r_[np.zeros(6), np.log(np.maximum(sizes, 1e-9) / scale)]
    upper = np.r_[np.full(6, np.inf), np.full(len(sizes), np.log(MAX_GROWTH))]
    result = least_squares(lambda p: unpack(p).surface_distance(points) / scale, start,
                           bounds=(-np.inf, upper), loss="soft_l1", f_scale=0.01,
                           max_nfev=max_nfev)
    return unpack(result.x)


def subsample(points: np.ndarray, count: int, seed: int = 0) -> np.ndarray:
    """At most `count` of `points`, drawn the same way for the same cloud."""
    points = np.asarray(points, float)
    if len(points) <= count:
        return points
    return points[np.random.default_rng(seed).choice(len(points), count, replace=False)]


def grid_residual(grid: np.ndarray, kind: str) -> float:
    """The RMS distance, in voxels, of a grid's occupied-voxel centres (GRID_POINTS of them at
    most) to the best primitive of class `kind` fitted through them."""
    points = subsample(voxel_centres(grid), GRID_POINTS)
    return fit_primitive(kind, points, max_nfev=GRID_MAX_NFEV).residual
