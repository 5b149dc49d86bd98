"""The scan checks on hand-made scenes: a box on a table seen from in front, left and above."""

import numpy as np

from pipeline.grasp_checks import (
    ScanCheckSpec,
    ScanView,
    check_grasp,
    choose_grasp,
    grasp_fields,
    scan_view,
    shadows,
)
from pipeline.grasping import Gripper, ranked_grasps
from shapes.primitives import Primitive

UP = np.array([0.0, 0.0, 1.0])
VIEWPOINT = np.array([-0.5, -1.0, 1.0])  # sees the box's top, front (-y) and left (-x) faces
STEP = 0.004  # the pipeline's voxel grid
GRIPPER, SPEC = Gripper(), ScanCheckSpec()


def _rectangle(axis: int, at: float, low, high) -> np.ndarray:
    """Grid points on the plane coordinate[axis] = at, the other two within low..high."""
    other = [i for i in range(3) if i != axis]
    u, v = (np.arange(lo, hi + 1e-9, STEP) for lo, hi in zip(low, high, strict=True))
    grid = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1).reshape(-1, 2)
    points = np.zeros((len(grid), 3))
    points[:, other], points[:, axis] = grid, at
    return points


def _box_scan(half=(0.03, 0.05, 0.04)) -> np.ndarray:
    """The faces of a box standing on z = 0 that VIEWPOINT sees: top, -y and -x."""
    hx, hy, hz = half
    return np.concatenate([_rectangle(2, 2 * hz, (-hx, -hy), (hx, hy)),
                           _rectangle(1, -hy, (-hx, 0.0), (hx, 2 * hz)),
                           _rectangle(0, -hx, (-hy, 0.0), (hy, 2 * hz))])


def _table() -> np.ndarray:
    table = _rectangle(2, 0.0, (-0.3, -0.3), (0.3, 0.3))
    return table[(np.abs(table[:, 0]) > 0.035) | (np.abs(table[:, 1]) > 0.055)]


def _box(dims=(0.06, 0.1, 0.08)) -> Primitive:
    return Primitive("cube", np.array(dims, float), np.eye(3), np.array([0, 0, dims[2] / 2]))


def _across_x_from_above(primitive):
    """The best candidate across the box's x faces, coming down."""
    return next(g for g in ranked_grasps(primitive, UP, primitive.translation, GRIPPER)
                if abs((g.points[1] - g.points[0])[0]) > 0 and np.allclose(g.approach, -UP))


def test_a_grasp_on_a_box_on_a_table_passes():
    box = _box()
    view = ScanView(_box_scan(), _table(), VIEWPOINT)
    chosen = choose_grasp(ranked_grasps(box, UP, box.translation, GRIPPER), view, GRIPPER, SPEC)
    assert chosen.failures == ()
    assert np.isclose(chosen.grasp.width, 0.06)
    # The left face is seen; the right one, turned away, meets the top face's edge.
    assert sorted(chosen.pads) == ["edge", "seen"]
    fields = grasp_fields(chosen)
    assert fields["grasp_rejected"] is None
    assert fields["grasp"]["checks"] == {"pad_surface": True, "friction_cone": True,
                                         "clearance": True}
    assert fields["grasp"]["candidates"] == {"tried": 1, "best_failed": None, "rejected": {}}


def test_a_pad_on_air_has_no_surface_under_it():
    too_wide = _box((0.1, 0.1, 0.08))  # the fit says 10 cm; the scan's box is 6 cm across x
    outcome = check_grasp(_across_x_from_above(too_wide), ScanView(_box_scan(), _table(),
                                                                   VIEWPOINT), GRIPPER, SPEC)
    assert outcome.failed == "pad_surface"


def test_a_neighbour_between_the_fingers_blocks_the_approach():
    box = _box()
    neighbour = _rectangle(0, 0.036, (-0.01, 0.0), (0.01, 0.1))  # between the face and the finger
    view = ScanView(_box_scan(), np.concatenate([_table(), neighbour]), VIEWPOINT)
    assert check_grasp(_across_x_from_above(box), view, GRIPPER, SPEC).failed == "clearance"
    alone = ScanView(_box_scan(), _table(), VIEWPOINT)
    assert check_grasp(_across_x_from_above(box), alone, GRIPPER, SPEC).failed is None


def test_measured_normals_tilted_beyond_the_friction_cone_fail():
    box = _box()
    scan = _box_scan()
    left = np.isclose(scan[:, 0], -0.03)
    # The left face as measured leans 35 degrees about y (atan(0.5) is 26.6 degrees).
    scan[left, 0] += np.tan(np.radians(35)) * (scan[left, 2] - 0.04)
    view = ScanView(scan, _table(), VIEWPOINT)
    assert check_grasp(_across_x_from_above(box), view, GRIPPER, SPEC).failed == "friction_cone"


def test_a_pad_whose_points_are_a_strip_gives_no_normal_on_a_face_turned_away():
    box = _box()
    grasp = _across_x_from_above(box)
    right = np.argmax(grasp.points[:, 0])
    scan = _box_scan()
    scan = scan[~np.isclose(scan[:, 2], 0.08)]  # the top face unseen, so it meets neither pad
    # A column of points down each pad, jittered along x by the sensor's noise: a face seen
    # edge-on, as a silhouette is. They fit no plane (PCA's least spread is along y).
    strips = [point + np.outer(np.arange(-2, 3) * STEP, [0, 0, 1])
              + np.outer(0.0015 * np.array([1, -1, 1, -1, 1]), [1, 0, 0])
              for point in grasp.points]
    # The right face, turned away from the sensor: its strip is the surface's edge.
    view = ScanView(np.concatenate([scan, strips[right]]), _table(), VIEWPOINT)
    outcome = check_grasp(grasp, view, GRIPPER, SPEC)
    assert outcome.failed is None and outcome.pads[right] == "edge"
    # The left face, which the sensor looks at: its strip is seen, and its plane must fit.
    left = np.isclose(scan[:, 0], -0.03)
    view = ScanView(np.concatenate([scan[~left], strips[1 - right]]), _table(), VIEWPOINT)
    assert check_grasp(grasp, view, GRIPPER, SPEC).failed == "friction_cone"


def test_a_flat_box_wider_than_the_opening_has_no_grasp_and_says_why():
    flat = _box((0.26, 0.28, 0.05))
    scan = np.concatenate([_rectangle(2, 0.05, (-0.13, -0.14), (0.13, 0.14)),
                           _rectangle(1, -0.14, (-0.13, 0.0), (0.13, 0.05))])
    chosen = choose_grasp(ranked_grasps(flat, UP, flat.translation, GRIPPER),
                          ScanView(scan, _table(), VIEWPOINT), GRIPPER, SPEC)
    assert grasp_fields(chosen) == {"grasp": None, "grasp_rejected": {
        "reason": "too_wide", "candidates": {"tried": 0, "best_failed": None, "rejected": {}}}}


def test_a_blocked_best_grasp_is_replaced_by_the_next_candidate():
    box = _box()
    neighbour = _rectangle(0, 0.045, (-0.05, 0.0), (0.05, 0.12))  # in the right finger's way
    view = ScanView(_box_scan(), np.concatenate([_table(), neighbour]), VIEWPOINT)
    candidates = ranked_grasps(box, UP, box.translation, GRIPPER)
    chosen = choose_grasp(candidates, view, GRIPPER, SPEC)
    assert chosen.failures[0] == "approach_blocked"
    assert chosen.grasp is not candidates[0]
    assert check_grasp(chosen.grasp, view, GRIPPER, SPEC).failed is None
    assert grasp_fields(chosen)["grasp"]["candidates"]["best_failed"] == "approach_blocked"


def test_a_grasp_as_wide_as_the_opening_lands_its_fingers_on_the_measured_face():
    half = (GRIPPER.max_width - 0.002) / 2  # the fingers open 1 mm beyond each face, no more
    box = _box((2 * half, 0.1, 0.08))
    scan = _box_scan((half, 0.05, 0.04))
    left = np.isclose(scan[:, 0], -half)
    grasp = _across_x_from_above(box)
    assert check_grasp(grasp, ScanView(scan, _table(), VIEWPOINT), GRIPPER, SPEC).failed is None
    scan[left, 0] -= 0.002 * (np.arange(left.sum()) % 2)  # the sensor's noise across the face
    view = ScanView(scan, _table(), VIEWPOINT)
    assert check_grasp(grasp, view, GRIPPER, SPEC).failed == "clearance"


def test_the_palm_spans_the_whole_opening_however_narrow_the_grasp():
    # A neighbour's overhang 6 cm beside a 6 cm grasp's line, just behind the fingers' backs: clear
    # of the fingers open at 8 cm, but the palm reaches 8.5 cm out each way (its rails).
    box = _box()
    grasp = _across_x_from_above(box)
    palm_height = box.dims[2] / 2 + GRIPPER.finger_length - GRIPPER.pad_size / 2 + 0.005
    overhang = _rectangle(2, palm_height, (0.06, -0.01), (0.07, 0.01))
    view = ScanView(_box_scan(), np.concatenate([_table(), overhang]), VIEWPOINT)
    assert check_grasp(grasp, view, GRIPPER, SPEC).failed == "clearance"
    assert check_grasp(grasp, ScanView(_box_scan(), _table(), VIEWPOINT), GRIPPER,
                       SPEC).failed is None


def test_a_finger_coming_down_on_the_object_itself_blocks_the_approach():
    # A lid overhanging the box's left side (a part the fit left out): the left finger, open
    # 1 cm beyond that side, would land on it.
    box = _box()
    lid = _rectangle(2, 0.09, (-0.06, -0.05), (0.03, 0.05))
    view = ScanView(np.concatenate([_box_scan(), lid]), _table(), VIEWPOINT)
    assert check_grasp(_across_x_from_above(box), view, GRIPPER, SPEC).failed == "clearance"


def test_a_face_hidden_in_the_middle_by_a_neighbour_is_gripped_where_it_is_seen():
    # A 25 x 5 x 19 cm box standing broadside to the sensor, a neighbour in front of it hiding
    # the middle of its front face (as two boxes in the real scenes): the pads slide along the
    # faces until the front one lands on measured surface, at its seen ends or under the top
    # face's measured edge.
    box = _box((0.25, 0.05, 0.19))
    front = _rectangle(1, -0.025, (-0.125, 0.0), (0.125, 0.19))
    scan = np.concatenate([_rectangle(2, 0.19, (-0.125, -0.025), (0.125, 0.025)),
                           front[np.abs(front[:, 0]) > 0.09],
                           _rectangle(0, -0.125, (-0.025, 0.0), (0.025, 0.19))])
    neighbour = _rectangle(1, -0.1, (-0.08, 0.0), (0.08, 0.2))
    view = ScanView(scan, np.concatenate([_table(), neighbour]), VIEWPOINT)
    chosen = choose_grasp(ranked_grasps(box, UP, box.translation, GRIPPER), view, GRIPPER, SPEC)
    # The back face is never seen: its pad meets the top face's measured edge, a strip.
    assert np.isclose(chosen.grasp.width, 0.05) and chosen.pads == ("edge", "seen")
    assert chosen.failures[0] == "no_surface_under_pad"  # the central candidates came first
    contacts = chosen.grasp.points
    assert np.all(np.abs(contacts[:, 0]) > 0.08) or np.all(contacts[:, 2] > 0.19 - 0.02)


def test_candidates_are_tried_in_the_order_given_not_re_sorted_by_score():
    # The ranking breaks near-ties (a cylinder's diameters) by the line of sight; a re-sort by the
    # exact score would undo it. Given worst first, the worst passing candidate is the one chosen.
    box = _box()
    view = ScanView(_box_scan(), _table(), VIEWPOINT)
    candidates = ranked_grasps(box, UP, box.translation, GRIPPER)
    passing = [g for g in candidates
               if g.score > 0 and check_grasp(g, view, GRIPPER, SPEC).failed is None]
    worst_first = sorted(passing, key=lambda g: g.score)
    assert worst_first[0].score < worst_first[-1].score
    assert choose_grasp(worst_first, view, GRIPPER, SPEC).grasp is worst_first[0]


def test_a_slab_the_pads_cannot_reach_clear_of_its_support_has_no_grasp_out_of_reach():
    # 1.3 cm tall, resting on its own bottom: a 2 cm pad at any contact would touch the support.
    slab = _box((0.06, 0.1, 0.013))
    scan = _rectangle(2, 0.013, (-0.03, -0.05), (0.03, 0.05))
    chosen = choose_grasp(ranked_grasps(slab, UP, slab.translation, GRIPPER),
                          ScanView(scan, _table(), VIEWPOINT), GRIPPER, SPEC)
    assert grasp_fields(chosen)["grasp_rejected"]["reason"] == "out_of_reach"


def test_the_space_hidden_behind_a_neighbour_blocks_the_fingers():
    # A neighbour's visible face 4.5 cm in front of the right finger's way down, seen from the
    # sensor: its points are clear of the fingers, but what they hide is where the finger goes.
    box = _box()
    grasp = _across_x_from_above(box)
    on_the_way = np.array([0.045, 0.0, 0.12])
    sight = (on_the_way - VIEWPOINT) / np.linalg.norm(on_the_way - VIEWPOINT)
    across = np.linalg.svd(sight[None])[2][1:]  # two directions square to the line of sight
    grid = np.arange(-2, 3) * STEP
    face = np.array([on_the_way - 0.045 * sight + u * across[0] + v * across[1]
                     for u in grid for v in grid])
    others = np.concatenate([_table(), face])
    assert check_grasp(grasp, ScanView(_box_scan(), others, VIEWPOINT), GRIPPER,
                       SPEC).failed is None  # the face's own points are out of the way
    hidden = ScanView(_box_scan(), others, VIEWPOINT,
                      shadows(face, VIEWPOINT, SPEC.occluded_depth))
    assert check_grasp(grasp, hidden, GRIPPER, SPEC).failed == "clearance"
    # The finger is deeper behind the face than 2 cm.
    shallow = ScanView(_box_scan(), others, VIEWPOINT, shadows(face, VIEWPOINT, 0.02))
    assert check_grasp(grasp, shallow, GRIPPER, SPEC).failed is None


def test_a_scan_view_hides_what_lies_behind_the_points_above_the_support():
    points = np.array([[0.0, 0, 0.05], [0.1, 0, 0.004], [0.1, 0, 0.03], [2.0, 0, 0.03]])
    view = scan_view(points, np.array([0]), VIEWPOINT, points[0], reach=0.5, up=UP, support=0.0,
                     occluded_depth=0.03)
    assert np.array_equal(view.own, points[:1])
    assert np.array_equal(view.others, points[1:3])  # the last is out of reach
    # Only the third hides anything: the second lies on the support.
    sight = (points[2] - VIEWPOINT) / np.linalg.norm(points[2] - VIEWPOINT)
    assert np.allclose(view.hidden, points[2] + np.outer([0.01, 0.02, 0.03], sight))
    # A sensor artefact is in no one's way and hides nothing.
    clean = scan_view(points, np.array([0]), VIEWPOINT, points[0], reach=0.5, up=UP,
                      support=0.0, occluded_depth=0.03, artefacts=[2])
    assert np.array_equal(clean.others, points[1:2]) and len(clean.hidden) == 0
