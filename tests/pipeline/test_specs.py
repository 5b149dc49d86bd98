"""The pipeline's parameters are checked when they are made: a wrong one names itself."""

import pytest

from pipeline.grasping import Gripper
from shapes import InputError
from tests.helpers import pipeline_spec


def test_pipeline_parameters_are_checked_by_name():
    assert pipeline_spec().scene.normal_radius == 0.01  # the Kinect preset by default
    with pytest.raises(InputError, match=r"unknown key scene.radius_typo"):
        pipeline_spec("+scene.radius_typo=1")


@pytest.mark.parametrize("override, message", [
    ("voxel_size=0", "voxel_size must be > 0, got 0"),
    ("voxel_size=abc", "voxel_size must be a number, got 'abc'"),
    ("voxel_size=true", "voxel_size must be a number, got True"),
    ("scene.tolerance=0", "scene.tolerance must be > 0, got 0"),
    ("scene.normal_radius=0.04", "scene.normal_radius must be < don_radius (0.04), got 0.04"),
    ("scene.margin=-0.01", "scene.margin must be >= 0, got -0.01"),
    ("scene.aligned=1.5", "scene.aligned must lie in [0, 1], got 1.5"),
    ("scene.aligned_deg=0", "scene.aligned_deg must lie in (0, 90] degrees, got 0"),
    ("scene.min_object=0", "scene.min_object must be >= 1, got 0"),
    ("scene.max_object=10", "scene.min_object must be <= max_object (10), got 50"),
    ("scene.split=maybe", "scene.split must be true or false, got 'maybe'"),
    ("scale_to_spacing=maybe", "scale_to_spacing must be true or false, got 'maybe'"),
    ("parts.neighbours=2.5", "parts.neighbours must be an integer, got 2.5"),
    ("parts.confidence=-0.1", "parts.confidence must lie in [0, 1], got -0.1"),
    ("parts.iterations=0", "parts.iterations must be >= 1, got 0"),
    ("gripper.min_width=0.2", "gripper.min_width must be <= max_width (0.15), got 0.2"),
    ("gripper.friction=0", "gripper.friction must be > 0, got 0"),
])
def test_a_wrong_config_value_is_one_line_naming_it(override, message):
    with pytest.raises(InputError) as raised:
        pipeline_spec(override)
    assert str(raised.value) == message


def test_a_gripper_that_cannot_open_is_refused():
    with pytest.raises(InputError, match=r"^min_width must be <= max_width \(0.01\), got 0.02$"):
        Gripper(min_width=0.02, max_width=0.01)
    with pytest.raises(InputError, match="min_width must be > 0"):
        Gripper(min_width=0)


def test_only_a_cloud_sparser_than_a_dense_scan_on_the_grid_is_scaled_to():
    spec = pipeline_spec()  # a 4 mm grid: a dense scan's points have 3.8 mm each
    assert spec.length_scale(0.0038) == spec.length_scale(0.0045) == 1.0
    assert spec.length_scale(0.0095) == pytest.approx(2.5)
    assert spec.length_scale(3.8) == 4.0  # millimetres read as metres: no scale helps
    assert pipeline_spec("scale_to_spacing=false").length_scale(0.0095) == 1.0
    assert pipeline_spec("lengths=laser").length_scale(0.0095) == 1.0  # its 1 cm grid


def test_a_sparser_cloud_has_wider_neighbourhoods_and_fewer_points_in_them():
    spec = pipeline_spec()
    assert spec.scaled(1.0) is spec
    sparse = spec.scaled(2.0)
    assert sparse.scene.normal_radius == pytest.approx(0.02)
    assert sparse.scene.don_radius == pytest.approx(0.08)
    assert sparse.scene.tolerance == pytest.approx(0.02)
    assert (sparse.scene.min_object, sparse.scene.min_piece, sparse.scene.min_background) == (
        12, 50, 25)
    assert (sparse.parts.normal_radius, sparse.parts.min_part) == (pytest.approx(0.02), 12)
    assert sparse.grasp_checks.surface_tolerance == pytest.approx(0.012)
    assert sparse.grasp_checks.min_pad_points == 3  # never fewer than a plane needs
    # What the objects and the gripper are does not change with the sensor.
    for name in ("margin", "min_height", "occluded_gap", "convex_gap", "support_side"):
        assert getattr(sparse.scene, name) == getattr(spec.scene, name)
    assert sparse.gripper == spec.gripper and sparse.voxel_size == spec.voxel_size
