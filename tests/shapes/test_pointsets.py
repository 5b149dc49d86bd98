import numpy as np
import pytest

from shapes import InputError
from shapes.pointsets import grid_point_set, normalise, point_set, split_point_sets
from shapes.voxelize import VoxelSpec, voxelize


def _cloud(count=500, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal([0.3, -0.2, 0.1], [0.05, 0.02, 0.08], (count, 3))


@pytest.mark.parametrize("spec", [VoxelSpec(), VoxelSpec(size=20, center="box"),
                                  VoxelSpec(scale="magnify", magnification=40.0)])
def test_points_are_normalised_as_the_voxelizer_grids_them(spec):
    cloud = _cloud()
    unit = normalise(cloud, spec)
    assert np.abs(unit).max() < 1
    # the normalised points, voxelized in half-grid units, fill the voxelizer's voxels
    half = spec.size / 2
    grid = np.zeros((spec.size,) * 3, np.uint8)
    grid[tuple(np.floor(unit * half + half).astype(int).T)] = 1
    assert np.array_equal(grid, voxelize(cloud, spec))


def test_fit_scaling_reaches_the_grid_face_whatever_the_object_size():
    small, large = normalise(_cloud(), VoxelSpec()), normalise(_cloud() * 40, VoxelSpec())
    np.testing.assert_allclose(small, large, atol=1e-9)
    assert np.abs(small).max() == pytest.approx(1, abs=1e-5)


def test_point_sets_are_seeded_and_drawn_with_replacement_when_short():
    few = _cloud(count=10)
    drawn = point_set(few, 64, VoxelSpec(), np.random.default_rng(0))
    assert drawn.shape == (64, 3) and drawn.dtype == np.float32
    assert len(np.unique(drawn, axis=0)) == 10  # every draw is one of the cloud's points
    assert np.array_equal(drawn, point_set(few, 64, VoxelSpec(), np.random.default_rng(0)))
    many = point_set(_cloud(), 64, VoxelSpec(), np.random.default_rng(0))
    assert len(np.unique(many, axis=0)) == 64  # no repeats where there are enough


def test_split_point_sets_cut_clouds_at_their_offsets():
    clouds = [_cloud(30, 1), _cloud(80, 2) + 5]
    points = np.concatenate(clouds)
    sets = split_point_sets(points, np.array([0, 30, 110]), 16, VoxelSpec(), seed=1)
    assert sets.shape == (2, 16, 3)
    for cloud, drawn in zip(clouds, sets, strict=True):
        normalised = normalise(cloud, VoxelSpec()).astype(np.float32)
        assert all((normalised == point).all(axis=1).any() for point in drawn)


def test_a_grid_becomes_its_occupied_voxels_centres():
    grid = voxelize(_cloud(), VoxelSpec(size=10))
    drawn = grid_point_set(grid, int(grid.sum()), np.random.default_rng(0))  # each voxel once
    voxels = np.floor(drawn * 5 + 5).astype(int)
    assert grid[tuple(voxels.T)].all() and len(np.unique(voxels, axis=0)) == grid.sum()
    with pytest.raises(InputError, match="occupancy grid is empty"):
        grid_point_set(np.zeros((10, 10, 10)), 8, np.random.default_rng(0))
