import numpy as np
import pytest

from graspsim.closure import centre_of_mass, check_grasp, force_closure
from pipeline.grasping import Grasp, approach_direction
from shapes import InputError
from shapes.primitives import Primitive

UP = np.array([0.0, 0.0, 1.0])
PAIR = np.array([[-0.05, 0.0, 0.05], [0.05, 0.0, 0.05]])


def _grasp(points):
    points = np.asarray(points, float)
    return Grasp(points, np.zeros((2, 3)), float(np.linalg.norm(points[1] - points[0])), 1.0,
                 approach_direction(points, UP))


def test_an_antipodal_pair_is_force_closure():
    assert force_closure(PAIR, [[1.0, 0, 0], [-1.0, 0, 0]], mu=0.5)


def test_contacts_whose_line_leaves_the_friction_cone_are_not():
    tilted = np.array([[1.0, 1.0, 0], [-1.0, 0, 0]]) / np.array([[np.sqrt(2)], [1]])
    assert not force_closure(PAIR, tilted, mu=0.5)  # 45 degrees > atan(0.5) = 26.6
    assert force_closure(PAIR, tilted, mu=1.2)  # 45 degrees < atan(1.2) = 50.2


def test_coincident_contacts_are_refused():
    with pytest.raises(InputError, match="distinct"):
        force_closure([[0, 0, 0], [0, 0, 0]], [[1, 0, 0], [-1, 0, 0]], mu=0.5)


def test_the_check_finds_the_contacts_on_the_true_mesh():
    box = Primitive("cube", np.array([0.06, 0.1, 0.1]), np.eye(3), np.array([0, 0, 0.05]))
    # Planned 1 cm outside the faces: the contacts are where the line meets the mesh.
    check = check_grasp(_grasp([[-0.04, 0.02, 0.05], [0.04, 0.02, 0.05]]), box, mu=0.5)
    assert check.force_closure
    assert np.allclose(check.points, [[-0.03, 0.02, 0.05], [0.03, 0.02, 0.05]], atol=1e-6)
    assert np.allclose(check.normals, [[1, 0, 0], [-1, 0, 0]], atol=1e-6)  # inward
    assert check.com_distance == pytest.approx(0.02, abs=1e-6)


def test_a_line_across_a_cone_s_flank_is_outside_a_slippery_cone_and_a_miss_is_no_closure():
    cone = Primitive("cone", np.array([0.1, 0.1, 0.2]), np.eye(3), np.array([0, 0, 0.1]))
    flank = _grasp([[-0.06, 0, 0.1], [0.06, 0, 0.1]])  # the flank leans 14 degrees off the line
    assert check_grasp(flank, cone, mu=0.5).force_closure
    assert not check_grasp(flank, cone, mu=0.2).force_closure  # atan(0.2) = 11.3 degrees
    miss = check_grasp(_grasp([[-0.06, 0.2, 0.1], [0.06, 0.2, 0.1]]), cone, mu=0.5)
    assert not miss.force_closure and miss.points is None
    assert miss.com_distance == pytest.approx(np.hypot(0.2, 0.1 - 0.05), abs=1e-4)


def test_the_centre_of_mass_of_a_cone_lies_a_quarter_up_its_axis():
    cone = Primitive("cone", np.array([0.1, 0.1, 0.2]), np.eye(3), np.array([0, 0, 0.1]))
    assert np.allclose(centre_of_mass(cone.mesh()), [0, 0, 0.05], atol=1e-4)



def test_a_line_through_one_corner_only_is_no_closure():
    box = Primitive("cube", np.array([0.1, 0.1, 0.1]), np.eye(3), np.array([0.0, 0.0, 0.05]))
    # In the top face's plane, across the corner (0.05, 0.05, 0.1) and nowhere else.
    check = check_grasp(_grasp([[0.0, 0.1, 0.1], [0.1, 0.0, 0.1]]), box, mu=0.5)
    assert not check.force_closure and check.points is None
