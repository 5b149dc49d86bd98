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
