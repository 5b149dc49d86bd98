import numpy as np
import pytest

pytest.importorskip("mujoco", reason="grasp trials need the sim extra (pip install -e '.[sim]')")

from graspsim.picture import drawing, picture
from graspsim.trial import TrialSpec, run_trial
from pipeline.grasping import Grasp, Gripper, approach_direction, best_grasp
from shapes import InputError
from shapes.primitives import Primitive

UP = np.array([0.0, 0.0, 1.0])
GRAVITY = 9.81
CAN = Primitive("cylinder", np.array([0.07, 0.07, 0.12]), np.eye(3), np.array([0, 0, 0.06]))


def _grasp(points):
    points = np.asarray(points, float)
    line = points[1] - points[0]
    normals = np.stack([-line, line]) / np.linalg.norm(line)
    return Grasp(points, normals, float(np.linalg.norm(line)), 1.0,
                 approach_direction(points, UP))


def _can_grasp():
    """Across the axis at mid-height, from above: what the pipeline proposes for the true can."""
    return best_grasp(CAN, UP, CAN.translation)


def test_a_standing_can_grasped_across_its_axis_is_lifted_and_held():
    result = run_trial([CAN], 0, _can_grasp()).result
    assert result.success and result.reason is None and result.collided_with == ""
    assert result.object_rise == pytest.approx(0.15, abs=0.01)
    assert result.final_gap == pytest.approx(0.07, abs=0.005) and result.drift < 0.002
    assert result.object_mass == pytest.approx(500 * np.pi * 0.035 ** 2 * 0.12, rel=0.01)


def test_a_grasp_along_up_into_the_table_collides():
    # The jaws close vertically: the lower finger's pad lies under the table top.
    result = run_trial([CAN], 0, _grasp([[0, 0, 0.0], [0, 0, 0.12]])).result
    assert not result.success and result.reason == "collision"
    assert result.collided_with == "table"


def test_a_box_wider_than_the_opening_is_not_lifted():
    box = Primitive("cube", np.array([0.2, 0.2, 0.1]), np.eye(3), np.array([0, 0, 0.05]))
    grasp = _grasp([[-0.1, 0, 0.05], [0.1, 0, 0.05]])
    result = run_trial([box], 0, grasp, Gripper(max_width=0.15)).result
    assert not result.success and result.reason == "collision"  # a finger lands on its top


def test_a_finger_coming_down_on_a_neighbour_collides():
    neighbour = Primitive("cube", np.array([0.04, 0.04, 0.14]), np.eye(3),
                          np.array([0, 0.07, 0.07]))  # where finger 0 comes down
    result = run_trial([CAN, neighbour], 0, _can_grasp()).result
    assert result.reason == "collision" and result.collided_with == "neighbour"


def test_closing_beside_the_object_misses():
    beside = _can_grasp().points + np.array([0.12, 0, 0])
    assert run_trial([CAN], 0, _grasp(beside)).result.reason == "missed"


def test_no_grasp_is_a_failure_of_its_own():
    result = run_trial([CAN], 0, None).result
    assert not result.success and result.reason == "no_grasp"


@pytest.mark.parametrize(("factor", "reason"), [(0.6, "slipped"), (1.5, None)])
def test_friction_holds_the_can_only_when_it_can_carry_its_weight(factor, reason):
    # Two pads pressing with F each hold up to 2 mu F: the can slips below mu = m g / (2 F).
    spec = TrialSpec(force=20.0)
    mass = 500 * np.pi * 0.035 ** 2 * 0.12
    marginal = mass * GRAVITY / (2 * spec.force)
    result = run_trial([CAN], 0, _can_grasp(), spec=TrialSpec(friction=factor * marginal)).result
    assert result.reason == reason


def test_trial_specs_are_checked():
    with pytest.raises(InputError, match=r"friction must be > 0, got 0"):
        TrialSpec(friction=0)
    with pytest.raises(InputError, match="slip_tolerance"):
        TrialSpec(slip_tolerance=0.2, lift=0.15)
    with pytest.raises(InputError, match="target"):
        run_trial([CAN], 1, _can_grasp())


def test_pictures_show_the_final_state():
    trial = run_trial([CAN], 0, _can_grasp())
    for image in (picture(trial, 160, 120), drawing(trial, 160, 120)):
        assert image.shape == (120, 160, 3) and image.dtype == np.uint8
        assert image.std() > 10  # something is drawn, not a blank frame
