import numpy as np

from pipeline.grasping import Gripper, best_grasp, candidates, ranked_grasps, score
from shapes.primitives import Primitive

UP = np.array([0.0, 0.0, 1.0])


def _box(dims, centre=(0, 0, 0)):
    return Primitive("cube", np.array(dims, float), np.eye(3), np.array(centre, float))


def test_a_box_is_never_gripped_along_up():
    pairs = candidates(_box([0.2, 0.06, 0.1]), UP)
    assert len(pairs) == 2
    assert all(abs((p[1] - p[0]) @ UP) < 1e-9 for p, _ in pairs)


def test_the_best_box_grasp_is_across_its_narrow_side_through_the_centre():
    grasp = best_grasp(_box([0.2, 0.06, 0.1], (0, 0, 0.05)), UP, np.array([0, 0, 0.05]),
                       Gripper(max_width=0.15))
    assert np.isclose(grasp.width, 0.06)  # 0.2 does not fit the gripper
    assert np.allclose(sorted(grasp.points[:, 1]), [-0.03, 0.03])
    assert grasp.score == 1.0


def test_a_standing_cylinder_is_gripped_across_a_diameter():
    cylinder = Primitive("cylinder", np.array([0.08, 0.08, 0.2]), np.eye(3), np.zeros(3))
    grasp = best_grasp(cylinder, UP, np.zeros(3))
    assert np.isclose(grasp.width, 0.08) and abs((grasp.points[1] - grasp.points[0]) @ UP) < 1e-9


def test_a_cone_is_gripped_across_its_flank_above_the_table_and_a_sphere_on_a_diameter():
    cone = Primitive("cone", np.array([0.1, 0.1, 0.2]), np.eye(3), np.array([0, 0, 0.1]))
    grasp = best_grasp(cone, UP, np.array([0, 0, 0.05]))
    assert np.isclose(grasp.points[0, 2], grasp.points[1, 2])
    assert grasp.points[0, 2] - Gripper().pad_size / 2 >= 0.003  # the pads clear the table
    assert np.allclose(cone.surface_distance(grasp.points), 0, atol=1e-9)
    half_angle = np.arctan(0.05 / 0.2)
    assert np.allclose(grasp.normals @ UP, np.sin(half_angle))  # the flank's normals
    assert 0 < grasp.score < 1  # off the line by the half-angle, within the friction cone
    ball = Primitive("sphere", np.full(3, 0.12), np.eye(3), np.array([0, 0, 0.06]))
    grasp = best_grasp(ball, UP, ball.translation)
    assert np.isclose(grasp.width, 0.12) and np.allclose(grasp.points[:, 2], 0.06)


def test_scores_fall_off_the_friction_cone_and_away_from_the_centre_of_mass():
    points = np.array([[-0.05, 0, 0], [0.05, 0, 0]])
    normals = np.array([[-1.0, 0, 0], [1.0, 0, 0]])
    gripper = Gripper(friction=0.5)
    assert score(points, normals, np.zeros(3), gripper) == 1.0
    tilted = np.array([[-1.0, 1.0, 0], [1.0, 0, 0]]) / np.array([[np.sqrt(2)], [1]])
    assert score(points, tilted, np.zeros(3), gripper) == 0.0  # 45 deg > atan(0.5)
    assert 0 < score(points, normals, np.array([0, 0.05, 0]), gripper) < 1
    assert score(points * 10, normals, np.zeros(3), gripper) == 0.0  # wider than the opening


def test_the_grasp_of_a_part_passes_through_the_whole_objects_centre_of_mass():
    # A mug-like object: the fitted body is the cylinder; its handle pulls the centre of mass out
    # to +x and down; the jaws slide down the axis and close across the diameter in line with it.
    body = Primitive("cylinder", np.array([0.08, 0.08, 0.1]), np.eye(3), np.array([0, 0, 0.05]))
    whole_centre = np.array([0.01, 0.0, 0.03])
    grasp = best_grasp(body, UP, whole_centre)
    line = (grasp.points[1] - grasp.points[0]) / grasp.width
    assert np.linalg.norm(np.cross(whole_centre - grasp.points[0], line)) < 1e-9
    assert body.surface_distance(grasp.points).max() < 1e-9
    box = _box([0.2, 0.06, 0.1], (0, 0, 0.05))
    off_centre = np.array([0.07, 0.0, 0.02])
    grasp = best_grasp(box, UP, off_centre)
    assert np.allclose(grasp.points[:, [0, 2]], [[0.07, 0.02], [0.07, 0.02]])
    assert box.surface_distance(grasp.points).max() < 1e-9
    assert grasp.score == 1.0
    beyond = best_grasp(box, UP, np.array([0.5, 0.0, 0.05]))  # outside: held at the box's end
    assert np.allclose(beyond.points[:, 0], 0.1)


def test_the_gripper_comes_down_across_a_level_grasp_line():
    grasp = best_grasp(_box([0.2, 0.06, 0.1], (0, 0, 0.05)), UP, np.array([0, 0, 0.05]))
    assert np.allclose(grasp.approach, -UP)
    assert abs(grasp.approach @ (grasp.points[1] - grasp.points[0])) < 1e-9


def test_a_flat_cone_cannot_be_held_across_its_flank():
    # Half-angle 63 degrees: far outside the friction cone (27 degrees at friction 0.5).
    flat = Primitive("cone", np.array([0.12, 0.12, 0.03]), np.eye(3), np.array([0, 0, 0.015]))
    assert best_grasp(flat, UP, np.array([0, 0, 0.008])) is None


def test_no_pad_reaches_down_to_the_support():
    lying = Primitive("cylinder", np.array([0.02, 0.02, 0.12]),
                      np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float), np.array([0, 0, 0.01]))
    for grasp in ranked_grasps(lying, UP, lying.translation):
        assert grasp.points[:, 2].min() - Gripper().pad_size / 2 >= 0.003 - 1e-9


def test_a_box_fitted_short_of_the_table_is_held_clear_of_the_table_not_of_its_own_bottom():
    # A 24 mm slab whose hidden bottom the fit drew up to its lowest points, 11 mm above the
    # table (segmentation keeps only what rises a margin above the plane).
    fitted = Primitive("cube", np.array([0.1, 0.08, 0.013]), np.eye(3), np.array([0, 0, 0.0175]))
    assert ranked_grasps(fitted, UP, fitted.translation) == []
    held = ranked_grasps(fitted, UP, fitted.translation, support=0.0)
    assert held and all(g.points[:, 2].min() - Gripper().pad_size / 2 >= 0.003 - 1e-9
                        for g in held)


def test_a_sphere_turned_in_its_frame_is_held_as_it_is_unturned():
    # A sphere's fitted frame is arbitrary: the palm must clear the sphere, not its frame's box.
    c, s = np.cos(1.0), np.sin(1.0)
    turned = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, c, -s],
                                                                        [0, s, c]])
    centre = np.array([0, 0, 0.07])
    grasps = [ranked_grasps(Primitive("sphere", np.full(3, 0.14), rotation, centre), UP, centre)
              for rotation in (np.eye(3), turned)]
    assert len(grasps[1]) == len(grasps[0]) > 0
    assert np.allclose([g.width for g in grasps[1]], 0.14)


def test_with_the_sensor_known_equal_grasps_go_across_its_line_of_sight_first():
    cylinder = Primitive("cylinder", np.array([0.08, 0.08, 0.2]), np.eye(3),
                         np.array([0, 0, 0.1]))
    for viewpoint in ([0.0, -1.0, 0.8], [1.0, 0.0, 0.8], [0.7, 0.7, 0.8]):
        first = ranked_grasps(cylinder, UP, cylinder.translation, viewpoint=viewpoint)[0]
        line = (first.points[1] - first.points[0]) / first.width
        sight = np.array(viewpoint) - first.points.mean(axis=0)
        level = sight - (sight @ UP) * UP
        # Twelve diameters, 15 degrees apart: the first is within 7.5 degrees of across the view.
        assert abs(line @ level) / np.linalg.norm(level) <= np.sin(np.radians(7.5)) + 1e-9
        assert np.isclose(first.score, ranked_grasps(cylinder, UP, cylinder.translation)[0].score)


def _lying_cylinder(tilt_deg):
    """A can 8 cm across and 24 cm long lying along x, its axis tilted `tilt_deg` out of level
    (a fit's axis is never exactly level)."""
    t = np.radians(tilt_deg)
    axis = np.array([np.cos(t), 0, np.sin(t)])
    rotation = np.stack([np.cross([0, 1.0, 0], axis), [0, 1.0, 0], axis], axis=1)
    return Primitive("cylinder", np.array([0.08, 0.08, 0.24]), rotation, np.array([0, 0, 0.04]))


def test_a_lying_cylinders_diameters_slide_along_its_axis_level_or_not():
    # Where a neighbour in front hides a can's middle, a grasp slid along it can still land on
    # measured surface.
    for tilt in (0.0, 0.5):
        cylinder = _lying_cylinder(tilt)
        diameters = [g for g in ranked_grasps(cylinder, UP, cylinder.translation)
                     if np.isclose(g.width, 0.08)]
        along = {round(float((g.points.mean(axis=0) - cylinder.translation)
                             @ cylinder.rotation[:, 2]), 3) for g in diameters}
        assert len(along) >= 15 and max(along) >= 0.09 and min(along) <= -0.09
        assert cylinder.surface_distance(np.concatenate([g.points for g in diameters])).max() < 1e-9
