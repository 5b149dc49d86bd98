import numpy as np
import pytest

pytest.importorskip("mujoco", reason="grasp trials need the sim extra (pip install -e '.[sim]')")

from graspsim.proposals import oracle_grasp, true_view
from graspsim.trial import run_trial
from pipeline.grasping import Gripper, best_grasp
from shapes.primitives import Primitive

UP = np.array([0.0, 0.0, 1.0])
CAN = Primitive("cylinder", np.array([0.07, 0.07, 0.12]), np.eye(3), np.array([0, 0, 0.06]))


def _post_where_the_best_grasp_comes_down() -> Primitive:
    """A thin tall post 1 cm outside the can, where a finger of its best grasp comes down."""
    contact = best_grasp(CAN, UP, CAN.translation).points[0]
    outward = contact[:2] / np.linalg.norm(contact[:2])
    return Primitive("cube", np.array([0.015, 0.015, 0.2]), np.eye(3),
                     np.array([*(outward * 0.0525), 0.1]))


def test_the_oracle_grasps_the_can_across_a_diameter_clear_of_a_neighbour():
    post = _post_where_the_best_grasp_comes_down()
    scene = [CAN, post]
    assert run_trial(scene, 0, best_grasp(CAN, UP, CAN.translation)).result.reason == "collision"
    grasp = oracle_grasp(scene, 0, CAN.translation, Gripper())
    assert run_trial(scene, 0, grasp).result.success


def test_alone_the_oracle_proposes_the_best_grasp():
    best = best_grasp(CAN, UP, CAN.translation)
    assert np.allclose(oracle_grasp([CAN], 0, CAN.translation, Gripper()).points, best.points)


def test_the_true_view_holds_the_target_apart_from_the_table_and_its_neighbours():
    post = _post_where_the_best_grasp_comes_down()
    view = true_view([CAN, post], 0, reach=0.3)
    assert np.all(CAN.surface_distance(view.own) < 2e-3)
    on_post = post.surface_distance(view.others) < 2e-3
    on_table = np.abs(view.others[:, 2]) < 1e-9
    assert on_post.any() and on_table.any() and np.all(on_post | on_table)
    assert np.all(np.linalg.norm(view.others - CAN.translation, axis=1) <= 0.3)
