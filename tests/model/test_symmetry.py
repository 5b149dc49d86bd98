"""The eight symmetries about up: what training draws from and a symmetric classifier averages."""

import numpy as np

from model.symmetry import COUNT, all_symmetries, mirror, turn
from shapes.voxelize import VoxelSpec, voxelize


def _asymmetric_grids(count, size=6, seed=0):
    return (np.random.default_rng(seed).random((count, size, size, size)) < 0.3).astype(np.uint8)


def test_all_symmetries_are_the_eight_distinct_copies_of_the_square_about_up():
    grids = _asymmetric_grids(3)
    copies = all_symmetries(grids)
    assert copies.shape == (COUNT, *grids.shape) and copies.dtype == grids.dtype
    assert np.array_equal(copies[0], grids)
    for index, grid in enumerate(grids):
        expected = [np.rot90(m, k, axes=(0, 1)) for k in range(4) for m in (grid, grid[::-1])]
        found = [copy[index] for copy in copies]
        assert all(any(np.array_equal(f, e) for e in expected) for f in found)
        assert len({f.tobytes() for f in found}) == COUNT
        # up is never moved: each horizontal layer keeps its occupancy
        assert all(f.sum(axis=(0, 1)).tolist() == grid.sum(axis=(0, 1)).tolist() for f in found)


def test_point_sets_move_as_their_grids_do():
    rng = np.random.default_rng(4)
    sets = rng.normal(0, 1, (5, 40, 3)).astype(np.float32)
    sets -= sets.mean(axis=1, keepdims=True)  # the voxelizer centres grids on the mass
    spec = VoxelSpec(size=10)
    grids = np.stack([voxelize(s, spec) for s in sets])
    for moved_sets, moved_grids in zip(all_symmetries(sets), all_symmetries(grids), strict=True):
        assert np.array_equal(np.stack([voxelize(s, spec) for s in moved_sets]), moved_grids)
    assert np.array_equal(turn(sets, np.zeros(5, int)), sets)
    assert np.array_equal(mirror(sets, np.zeros(5, bool)), sets)
    assert np.allclose(turn(turn(sets, np.full(5, 2)), np.full(5, 2)), sets)
