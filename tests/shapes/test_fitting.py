import numpy as np
import pytest

from shapes import CLASSES
from shapes.dataset import DatasetSpec, RimSpec, generate, render_shape
from shapes.fitting import MAX_GROWTH, fit_primitive, grid_residual
from shapes.kinds import get_kind
from shapes.kinds.base import inertia_frame
from shapes.primitives import Primitive
from shapes.scanner import ScannerSpec

CLEAN = DatasetSpec(rim=RimSpec(probability=0.0), views=(3, 3),
                    scanner=ScannerSpec(noise=False, dropout=0.0, grazing_deg=90.0))


def test_inertia_frame_of_a_box_of_points():
    rng = np.random.default_rng(0)
    local = rng.uniform(-0.5, 0.5, (5000, 3)) * [4.0, 2.0, 1.0]
    angle = 0.3
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                         [0, 0, 1]])
    points = local @ rotation.T + [1.0, 2.0, 3.0]
    frame = inertia_frame(points)
    assert np.allclose(frame.mass_centre, [1, 2, 3], atol=0.05)
    assert abs(frame.axes[0] @ rotation[:, 0]) > 0.999  # major axis along the long side
    assert np.allclose(frame.box_size, [4, 2, 1], atol=0.1)
    assert np.isclose(np.linalg.det(frame.axes), 1)


@pytest.mark.parametrize("kind", CLASSES)
def test_fits_recover_generated_primitives(kind):
    """Merged views of clean generated shapes: centre, size and axis close to the truth.

    What no view saw (the side resting on the floor) is not constrained, so the size may err by
    more than the rest.
    """
    errors = []
    for seed in range(4):
        sample = render_shape(kind, np.random.default_rng(seed), CLEAN)
        truth = sample.primitive
        points = sample.points[np.random.default_rng(seed).permutation(len(sample.points))[:1000]]
        fit = fit_primitive(kind, points.astype(float))
        scale = truth.dims.max()
        axis = abs(fit.primitive.rotation[:, 2] @ truth.rotation[:, 2])
        errors.append((np.linalg.norm(fit.primitive.translation - truth.translation) / scale,
                       np.abs(np.sort(fit.primitive.dims) - np.sort(truth.dims)).max() / scale,
                       fit.residual / scale, axis))
    centre, size, residual, axis = np.median(errors, axis=0)
    assert centre < 0.1 and size < 0.25 and residual < 0.02
    if kind in ("cylinder", "cone"):
        assert axis > np.cos(np.radians(10))


def test_a_box_is_drawn_in_to_its_points_where_a_face_has_none():
    """Points on the front, top and a side of a box: the fitted box as drawn too deep, too tall
    and too long keeps its seen faces (points on both sides of them) and brings the others in."""
    rng = np.random.default_rng(0)
    half = np.array([0.10, 0.05, 0.03])
    faces = [np.c_[rng.uniform(-1, 1, (300, 2)) * half[:2], np.full(300, half[2])],  # front
             np.c_[rng.uniform(-1, 1, 300) * half[0], np.full(300, half[1]),
                   rng.uniform(-1, 1, 300) * half[2]],  # top
             np.c_[np.full(300, half[0]), rng.uniform(-1, 1, (300, 2)) * half[1:]]]  # side
    points = np.concatenate(faces) + rng.normal(0, 0.001, (900, 3))
    beyond = np.array([0.04, 0.02, 0.03])
    drawn = Primitive("cube", 2 * half + beyond, np.eye(3), -beyond / 2)
    hugged = get_kind("cube").hug(drawn, points)
    low, high = hugged.translation - hugged.dims / 2, hugged.translation + hugged.dims / 2
    assert np.allclose(high, half, atol=1e-12)  # each seen face kept
    assert np.allclose(low, -half, atol=0.004)  # the back, bottom and far side brought in


def test_a_single_view_fit_ends_where_the_box_s_points_do():
    """One view of generated boxes: no face of the fitted box lies beyond the points (the
    least squares alone leaves the hidden faces wherever it started them)."""
    view = DatasetSpec(rim=RimSpec(probability=0.0), views=(1, 1),
                       scanner=ScannerSpec(noise=False, dropout=0.0, grazing_deg=90.0))
    for seed in range(6):
        points = render_shape("cube", np.random.default_rng(seed), view).points.astype(float)
        fit = fit_primitive("cube", points).primitive
        local = fit.to_local(points)
        reach = 0.005 * fit.dims.max()
        assert np.all(local.max(axis=0) >= fit.dims / 2 - reach)
        assert np.all(local.min(axis=0) <= -fit.dims / 2 + reach)


def test_a_cone_fitted_to_a_can_s_side_keeps_its_apex_near_the_points():
    # The seen half of a can's side: a cone whose apex runs off to infinity fits it ever better.
    rng = np.random.default_rng(0)
    angle, height = rng.uniform(0, np.pi, 2000), rng.uniform(0, 0.1, 2000)
    side = np.c_[0.04 * np.cos(angle), 0.04 * np.sin(angle), height]
    cone = fit_primitive("cone", side).primitive
    extent = float(np.ptp(side, axis=0).max())
    assert cone.dims.max() <= 2 * MAX_GROWTH * extent  # unbounded, 25 km
    assert np.sqrt(np.mean(cone.surface_distance(side) ** 2)) < 0.002
    assert fit_primitive("cylinder", side).primitive.dims == pytest.approx([0.08, 0.08, 0.1],
                                                                           abs=1e-3)


def test_a_primitive_s_grid_fits_its_class_and_two_spheres_fit_none():
    """grid_residual, an open-set score's fit: one view of each primitive, voxelized as the
    default recipe does, lies close to its class's fit; a pair of touching spheres lies far from
    the best fit of every class."""
    spec = DatasetSpec(rim=RimSpec(probability=0.0), views=(1, 1), splits={"test": 16}, seed=3)
    primitives = generate(spec, workers=1)["test"]
    own = [grid_residual(grid, CLASSES[label])
           for grid, label in zip(primitives.voxels, primitives.labels, strict=True)]
    pairs = generate(DatasetSpec(rim=RimSpec(probability=0.0), views=(1, 1), splits={"test": 8},
                                 seed=3, proportions={"other": 1}, negatives=("sphere_pair",)),
                     workers=1)["test"]
    best = [min(grid_residual(grid, kind) for kind in CLASSES) for grid in pairs.voxels]
    assert np.median(own) < 0.6  # voxels: a grid quantizes the surface by half a voxel
    assert np.median(best) > 1.8 * np.median(own)
    # Seen from where one sphere hides the other, a pair is a sphere: most, not all, fit worse.
    assert np.mean(np.array(best)[:, None] > np.array(own)[None]) > 0.75
