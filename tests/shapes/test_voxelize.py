import numpy as np
import pytest

from shapes import InputError
from shapes.voxelize import VoxelSpec, voxelize


def test_single_point_lands_in_the_centre_voxel():
    grid = voxelize(np.array([[0.3, -2.0, 5.0]]))
    assert grid.shape == (30, 30, 30) and grid.dtype == np.uint8
    assert np.argwhere(grid).tolist() == [[15, 15, 15]]


def test_fit_keeps_proportions_and_fills_the_longest_axis():
    # A segment along x of length 2 and one along y of length 1, crossing at their centres.
    t = np.linspace(-1, 1, 201)
    points = np.concatenate([np.stack([t, 0 * t, 0 * t], 1), np.stack([0 * t, t / 2, 0 * t], 1)])
    grid = voxelize(points, VoxelSpec(size=20, center="box"))
    xs, ys, _ = np.nonzero(grid)
    assert (xs.min(), xs.max()) == (0, 19)
    assert ys.max() - ys.min() + 1 == 10
    assert set(np.unique(grid)) == {0, 1}


def test_centre_of_mass_goes_to_the_grid_centre():
    # Nine points at x = 0 and one at x = 10: the centre of mass is x = 1.
    points = np.zeros((10, 3))
    points[-1, 0] = 10
    grid = voxelize(points, VoxelSpec(size=10, center="mass"))
    occupied = np.argwhere(grid)
    # 10 - 1 = 9 is the reach, so x = 0 sits 1/9 of half a grid below the centre.
    assert occupied.tolist() == [[4, 5, 5], [9, 5, 5]]


def test_magnify_is_a_fixed_scale_and_drops_points_outside():
    # One voxel is 0.1 units; the points at z = +-0.6 fall one voxel beyond each face of the grid.
    points = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.1, 0, 0.6], [0.1, 0, -0.6]])
    grid = voxelize(points, VoxelSpec(size=10, scale="magnify", magnification=10.0, center="box"))
    assert np.argwhere(grid).tolist() == [[4, 5, 5], [5, 5, 5], [6, 5, 5]]


def test_grid_size_is_a_parameter():
    points = np.random.default_rng(0).normal(size=(500, 3))
    for size in (8, 16, 64):
        grid = voxelize(points, VoxelSpec(size=size))
        assert grid.shape == (size,) * 3 and grid.any()


@pytest.mark.parametrize(("points", "message"), [
    (np.zeros((0, 3)), "empty"),
    (np.zeros((5, 2)), r"shape \(N, 3\)"),
    (np.array([[0, 0, 0], [np.nan, 0, 0], [np.inf, 1, 1]]), "2 non-finite points of 3"),
])
def test_bad_clouds_are_named(points, message):
    with pytest.raises(InputError, match=message):
        voxelize(points)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"size": 7}, "voxel.size must be an integer >= 8"),
    ({"scale": "zoom"}, "voxel.scale"),
    ({"center": "median"}, "voxel.center"),
    ({"magnification": 0}, "voxel.magnification"),
])
def test_bad_specs_are_named(kwargs, message):
    with pytest.raises(InputError, match=message):
        VoxelSpec(**kwargs)
