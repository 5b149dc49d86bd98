import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from shapes import InputError
from shapes.corruptions import FAMILIES, REMNANT_WIDTH, get_family, stream
from shapes.dataset import DatasetSpec, Sample
from shapes.primitives import Primitive
from shapes.voxelize import VoxelSpec, voxelize

SPEC = DatasetSpec()
SIDE = 0.1
CAMERA = np.array([0.5, -0.4, 0.45])


@pytest.fixture(scope="module")
def box() -> Sample:
    """A 10 cm box on the floor at the origin: the three faces the camera sees, every 4 mm."""
    u = np.arange(-SIDE / 2 + 0.002, SIDE / 2, 0.004)
    a, b = (g.ravel() for g in np.meshgrid(u, u))
    top = np.stack([a, b, np.full_like(a, SIDE)], 1)
    front = np.stack([np.full_like(a, SIDE / 2), a, b + SIDE / 2], 1)
    side = np.stack([a, np.full_like(a, -SIDE / 2), b + SIDE / 2], 1)
    points = np.concatenate([top, front, side]).astype(np.float32)
    primitive = Primitive("cube", np.full(3, SIDE), np.eye(3), np.array([0, 0, SIDE / 2]))
    return Sample(primitive, points, np.zeros(len(points), bool), voxelize(points),
                  CAMERA[None])


def _corrupt(sample, name, severity, seed=0):
    return get_family(name)(sample, severity, stream(seed, name, 0), SPEC)


def _added(corrupted, sample):
    """The corrupted cloud's points that are not points of `sample`."""
    distance = cKDTree(sample.points.astype(np.float64)).query(corrupted)[0]
    return corrupted[distance > 1e-9]


def _outside_box(points, tolerance=0.0):
    inside = (np.abs(points[:, :2]) < SIDE / 2 - tolerance).all(axis=1) & (
        points[:, 2] < SIDE - tolerance)
    return ~inside


@pytest.mark.parametrize("severity", [1, 5])
def test_rim_adds_floor_within_its_width_of_the_base(box, severity):
    width = FAMILIES["rim"].levels[severity - 1]
    added = _added(_corrupt(box, "rim", severity), box)
    assert len(added) > 50
    assert np.abs(added[:, 2]).max() < 0.01
    assert cKDTree(box.points).query(added)[0].max() <= width + 1e-9
    assert np.abs(added[:, :2]).max() <= SIDE / 2 + width


def test_floor_patch_adds_the_floor_beyond_the_footprint(box):
    multiple = FAMILIES["floor_patch"].levels[-1]
    added = _added(_corrupt(box, "floor_patch", 5), box)
    assert np.abs(added[:, 2]).max() < 0.01
    beyond = np.abs(added[:, :2]).max(axis=1) > SIDE / 2 + 0.01
    assert beyond.sum() > 100
    assert np.linalg.norm(added[:, :2], axis=1).max() <= multiple * SIDE / math.sqrt(2) + 1e-9


@pytest.mark.parametrize("severity", [1, 5])
def test_tilted_remnant_adds_a_band_of_a_tilted_plane(box, severity):
    tilt = FAMILIES["tilted_remnant"].levels[severity - 1]
    added = _added(_corrupt(box, "tilted_remnant", severity), box)
    assert len(added) > 100
    assert cKDTree(box.points).query(added)[0].max() <= REMNANT_WIDTH + 1e-9
    centred = added - added.mean(axis=0)
    normal = np.linalg.svd(centred, full_matrices=False)[2][-1]
    assert math.degrees(math.acos(abs(normal[2]))) == pytest.approx(tilt, abs=1.0)
    assert np.abs(centred @ normal).max() < 0.01


def test_density_leaves_at_most_its_count(box):
    assert len(_corrupt(box, "density", 5)) == 150
    assert len(_corrupt(box, "density", 1)) == 1000
    assert len(_added(_corrupt(box, "density", 5), box)) == 0


@pytest.mark.parametrize("severity", [1, 5])
def test_dropout_removes_its_fraction_of_the_points(box, severity):
    fraction = FAMILIES["dropout"].levels[severity - 1]
    kept = _corrupt(box, "dropout", severity)
    assert len(kept) == len(box.points) - round(fraction * len(box.points))
    assert len(_added(kept, box)) == 0


def test_noise_moves_points_along_their_camera_rays_only(box):
    moved = _corrupt(box, "noise", 5) - box.points
    rays = box.points - CAMERA
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    along = np.sum(moved * rays, axis=1)
    assert np.linalg.norm(moved - along[:, None] * rays, axis=1).max() < 1e-6
    # The scanner's sigma at these depths (about 0.75 m) is about 1.4 mm: x4 adds sqrt(15) x that.
    assert np.std(along) == pytest.approx(math.sqrt(15) * 0.0014, rel=0.2)


def _image(points):
    """The points in the image of the camera, which looks at the box's centre."""
    forward = np.array([0, 0, SIDE / 2]) - CAMERA
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0, 0, 1])
    right /= np.linalg.norm(right)
    relative = points - CAMERA
    return relative @ np.stack([right, np.cross(right, forward)]).T / (relative @ forward)[:, None]


@pytest.mark.parametrize("severity", [1, 5])
def test_occlusion_cuts_a_contiguous_part_of_the_image(box, severity):
    fraction = FAMILIES["occlusion"].levels[severity - 1]
    kept = _corrupt(box, "occlusion", severity)
    assert len(box.points) - len(kept) == round(fraction * len(box.points))
    image = _image(box.points.astype(np.float64))
    cut = cKDTree(kept).query(box.points)[0] > 1e-9
    # A straight line in the image has every cut point on one side, every kept one on the other.
    angles = np.linspace(0, 2 * math.pi, 3600, endpoint=False)
    across = image @ np.stack([np.cos(angles), np.sin(angles)])
    assert (across[cut].min(axis=0) > across[~cut].max(axis=0)).any()


def _cut(sample, kept):
    return cKDTree(kept).query(sample.points)[0] > 1e-9


@pytest.mark.parametrize("severity", [1, 5])
def test_band_occlusion_cuts_a_band_through_the_view_and_leaves_both_sides(box, severity):
    fraction = FAMILIES["band_occlusion"].levels[severity - 1]
    kept = _corrupt(box, "band_occlusion", severity)
    assert len(box.points) - len(kept) == round(fraction * len(box.points))
    cut = _cut(box, kept)
    # Along some direction of the image the cut points fill an interval with no kept point in it,
    # and kept points lie on both sides of it.
    angles = np.linspace(0, math.pi, 1800, endpoint=False)
    across = _image(box.points.astype(np.float64)) @ np.stack([np.cos(angles), np.sin(angles)])
    low, high = across[cut].min(axis=0), across[cut].max(axis=0)
    inside = (across[~cut] >= low) & (across[~cut] <= high)
    band = ~inside.any(axis=0)
    assert band.any()
    assert ((across[~cut] < low).any(axis=0) & (across[~cut] > high).any(axis=0))[band].any()
    # the edge occlusion of the same fraction leaves one side only
    edge = _cut(box, _corrupt(box, "occlusion", severity))
    assert not np.array_equal(edge, cut)


def test_a_wider_band_cuts_what_a_narrower_one_cut(box):
    narrow = _cut(box, _corrupt(box, "band_occlusion", 1))
    wide = _cut(box, _corrupt(box, "band_occlusion", 5))
    assert narrow.sum() < wide.sum() and not (narrow & ~wide).any()


@pytest.mark.parametrize("severity", [1, 5])
def test_neighbour_fragment_adds_points_outside_the_object_close_to_it(box, severity):
    fraction = FAMILIES["neighbour_fragment"].levels[severity - 1]
    added = _added(_corrupt(box, "neighbour_fragment", severity), box)
    assert 0 < len(added) <= round(fraction * len(box.points))
    assert _outside_box(added, tolerance=0.005).all()
    assert cKDTree(box.points).query(added)[0].min() < 0.03


@pytest.mark.parametrize("severity", [1, 5])
def test_up_error_rotates_by_its_angle_about_a_horizontal_axis(box, severity):
    degrees = FAMILIES["up_error"].levels[severity - 1]
    rotated = _corrupt(box, "up_error", severity)
    before = box.points - box.points.mean(axis=0)
    after = rotated - rotated.mean(axis=0)
    rotation = np.linalg.lstsq(before, after, rcond=None)[0].T
    assert np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-5)
    angle = math.degrees(math.acos((np.trace(rotation) - 1) / 2))
    assert angle == pytest.approx(degrees, abs=1e-3)
    # Only a rotation about a horizontal axis turns z by the whole angle.
    assert math.degrees(math.acos(rotation[2, 2])) == pytest.approx(degrees, abs=1e-3)


def test_scale_mode_voxelizes_at_a_fixed_scale(box):
    family = FAMILIES["scale_mode"]
    fit = VoxelSpec()
    assert family.voxel(fit, 1).scale == "magnify"
    assert family.voxel(fit, 5).magnification < family.voxel(fit, 1).magnification
    assert np.array_equal(_corrupt(box, "scale_mode", 3), box.points)


def _magnitude(name, sample, severity):
    """How much a family changed the box: points added or removed, displacement, or scale."""
    corrupted = _corrupt(sample, name, severity)
    if name == "scale_mode":
        return 1 / FAMILIES[name].voxel(VoxelSpec(), severity).magnification
    if name == "tilted_remnant":
        normal = np.linalg.svd(_added(corrupted, sample) - _added(corrupted, sample).mean(axis=0),
                               full_matrices=False)[2][-1]
        return math.acos(abs(normal[2]))
    if len(corrupted) == len(sample.points):
        return np.linalg.norm(corrupted - sample.points, axis=1).mean()
    return abs(len(corrupted) - len(sample.points))


@pytest.mark.parametrize("name", FAMILIES)
def test_severity_five_is_stronger_than_one(box, name):
    assert _magnitude(name, box, 5) > _magnitude(name, box, 1)


@pytest.mark.parametrize("name", FAMILIES)
def test_corruptions_are_deterministic_for_a_seed(box, name):
    first, again = _corrupt(box, name, 3), _corrupt(box, name, 3)
    assert np.array_equal(first, again)
    if name != "scale_mode":
        assert not np.array_equal(first, _corrupt(box, name, 3, seed=1))


def test_unknown_family_and_severity_are_one_line_errors(box):
    with pytest.raises(InputError, match=r"unknown corruption family 'fog' \(known: rim, ") as bad:
        get_family("fog")
    assert "\n" not in str(bad.value)
    with pytest.raises(InputError, match="severity must be one of"):
        _corrupt(box, "rim", 6)


@pytest.mark.slow
def test_benchmark_scores_a_tiny_split():
    from benchmarks.robustness import accuracy_table, extent_table, refusal_table, summary_line
    from evaluation.robustness import score
    from model.inference import Classifier

    classifier = Classifier("default")
    with pytest.raises(InputError, match="unknown corruption family"):
        score(classifier, 8, 0, ["rim", "fog"])
    results = score(classifier, 8, 0, ["rim", "dropout"])
    assert list(results["families"]) == ["rim", "dropout"]
    for figures in results["families"].values():
        assert len(figures["accuracy"]) == 5
        assert all(0 <= a <= 1 for a in figures["accuracy"])
    assert results["mean_corruption_accuracy"] == pytest.approx(np.mean(
        [results["families"][name]["mean_accuracy"] for name in ("rim", "dropout")]))
    assert "| rim |" in accuracy_table(results)
    assert summary_line(results).startswith("clean_accuracy=")
    # By the objects' extent: the bins count every shape, and each severity's accuracy is their
    # mean weighted by the bins' counts.
    counts = np.array(results["clean"]["count_by_extent"])
    assert counts.sum() == 8 and len(counts) == len(results["extent_edges"]) + 1
    for figures in results["families"].values():
        for accuracy, by_extent in zip(figures["accuracy"], figures["accuracy_by_extent"],
                                       strict=True):
            assert np.nansum(np.array(by_extent) * counts) / 8 == pytest.approx(accuracy)
    assert extent_table(results).splitlines()[2].startswith("| clean |")
    # The shipped checkpoint's rejector (its gate) refuses some of them; the class is not its.
    for figures in [results["clean"], *results["families"].values()]:
        assert len(figures["refused"]) == len(figures["accuracy"])
        assert all(0 <= r <= 1 for r in figures["refused"])
    assert refusal_table(results).splitlines()[-1].startswith("| **all corruptions** |")
    plain = score(Classifier("default", rejector=None), 8, 0, ["rim"])
    assert "refused" not in plain["clean"]
    assert plain["families"]["rim"]["accuracy"] == results["families"]["rim"]["accuracy"]
