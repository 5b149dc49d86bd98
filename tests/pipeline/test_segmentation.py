import numpy as np
import pytest

from pipeline.segmentation import (
    aligned_fraction,
    coarse_normals,
    difference_of_normals,
    estimate_normals,
    euclidean_clusters,
    is_background,
    point_spacing,
    region_growing,
    split_concave,
)
from shapes import InputError


def _plane(n=40, size=1.0, z=0.0):
    u = np.linspace(-size / 2, size / 2, n)
    x, y = np.meshgrid(u, u)
    return np.c_[x.ravel(), y.ravel(), np.full(x.size, z)]


def _sphere(n=2000, radius=0.1, centre=(0, 0, 0.1), seed=0):
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return np.asarray(centre) + radius * v / np.linalg.norm(v, axis=1, keepdims=True)


def test_normals_of_a_plane_face_the_viewpoint_and_it_is_flat():
    normals = estimate_normals(_plane(), radius=0.08, viewpoint=(0, 0, 5))
    assert np.allclose(normals.vectors, [0, 0, 1], atol=1e-6)
    assert normals.curvature.max() < 1e-6
    below = estimate_normals(_plane(), radius=0.08, viewpoint=(0, 0, -5))
    assert np.allclose(below.vectors, [0, 0, -1], atol=1e-6)


def test_normals_of_a_sphere_are_radial_and_curved():
    points = _sphere(4000)
    normals = estimate_normals(points, radius=0.03, viewpoint=(0, 0, 0.1))  # from its centre
    radial = (points - [0, 0, 0.1]) / 0.1
    assert np.abs(np.sum(normals.vectors * -radial, axis=1)).min() > 0.95
    assert np.median(normals.curvature) > 1e-3


def test_normals_far_from_the_origin_are_those_at_it():
    points, far = _sphere(4000), np.array([5e5, 4e6, 30.0])  # a georeferenced scan's coordinates
    near = estimate_normals(points, radius=0.03, viewpoint=(0, 0, 0.1))
    shifted = estimate_normals(points + far, radius=0.03, viewpoint=far + np.array([0, 0, 0.1]))
    assert np.allclose(shifted.vectors, near.vectors, atol=1e-5)
    assert np.allclose(shifted.curvature, near.curvature, atol=1e-5)


def test_a_point_with_fewer_than_three_neighbours_has_no_normal():
    lone = np.array([[2.0, 0, 0], [2.0, 0.01, 0], [-2.0, 0, 0]])  # a pair and a single point
    normals = estimate_normals(np.concatenate([_plane(), lone]), radius=0.08, viewpoint=(0, 0, 5))
    assert not normals.vectors[-3:].any() and not normals.curvature[-3:].any()
    assert np.allclose(normals.vectors[:-3], [0, 0, 1], atol=1e-6)


def test_coarse_normals_are_the_normals_at_their_radius_toward_the_viewpoint():
    points = _sphere(20000)  # 2 mm apart: a 3 cm disc holds ~700 points, 5 of its cells ~70
    radial = (points - [0, 0, 0.1]) / 0.1
    coarse = coarse_normals(points, 0.03, viewpoint=(0, 0, 0.1))  # from its centre
    full = estimate_normals(points, 0.03, viewpoint=(0, 0, 0.1)).vectors
    assert np.allclose(np.linalg.norm(coarse, axis=1), 1)
    assert np.sum(coarse * -radial, axis=1).min() > 0.99
    assert np.sum(coarse * full, axis=1).min() > 0.99
    assert np.allclose(coarse_normals(_plane(), 0.2, viewpoint=(0, 0, -5)), [0, 0, -1], atol=1e-6)


def test_don_is_zero_on_a_plane_and_large_on_an_object_at_its_scale():
    flat = difference_of_normals(_plane(), 0.05, 0.2, viewpoint=(0, 0, 5))
    assert np.linalg.norm(flat, axis=1).max() < 1e-6
    scene = np.concatenate([_plane(60), _sphere(2000)])  # a ball of radius 0.1 on the plane
    # The large radius spans the ball: there the two normals differ, far out on the floor not.
    don = np.linalg.norm(difference_of_normals(scene, 0.03, 0.2, viewpoint=(0, -1, 2)), axis=1)
    on_ball = don[3600:]
    far_floor = don[:3600][np.linalg.norm(scene[:3600, :2], axis=1) > 0.4]
    assert np.median(on_ball) > 0.3
    assert far_floor.max() < 1e-6
    with pytest.raises(InputError, match="0 < small < large"):
        difference_of_normals(_plane(), 0.2, 0.1)


def test_euclidean_clusters_follow_pcl_semantics():
    a = _sphere(300, 0.05, (0, 0, 0))
    b = _sphere(200, 0.05, (1, 0, 0), seed=1)
    lonely = np.array([[5.0, 5, 5]])
    clusters = euclidean_clusters(np.concatenate([a, b, lonely]), tolerance=0.05)
    assert [len(c) for c in clusters] == [300, 200, 1]
    assert set(clusters[1].tolist()) == set(range(300, 500))
    assert [len(c) for c in euclidean_clusters(np.concatenate([a, b, lonely]), 0.05,
                                               min_size=2, max_size=250)] == [200]
    assert euclidean_clusters(np.zeros((0, 3)), 0.1) == []


def test_the_background_test_tells_a_table_from_a_box_and_a_ball():
    table = estimate_normals(_plane(60, 1.0) + np.random.default_rng(0).normal(0, 1e-3, (3600, 3)),
                             0.05, viewpoint=(0, -1, 2)).vectors
    ball = estimate_normals(_sphere(3000), 0.03, viewpoint=(0, -1, 2)).vectors
    # Three faces of a box seen from a corner: no direction holds 80 % of the normals.
    box = np.repeat(np.eye(3), 100, axis=0)
    fraction, up = aligned_fraction(table)
    assert fraction > 0.95 and abs(up[2]) > 0.99
    assert is_background(table) and not is_background(ball) and not is_background(box)


def test_region_growing_splits_a_fold_and_keeps_a_smooth_surface_whole():
    floor = _plane(40, 1.0)
    wall = _plane(40, 1.0)[:, [0, 2, 1]] + np.array([0, 0.5, 0.5])  # x-z plane at y = 0.5
    fold = np.concatenate([floor, wall[wall[:, 2] > 0.01]])
    normals = estimate_normals(fold, 0.06, viewpoint=(0, -2, 2))
    regions = region_growing(fold, normals, neighbours=12, smoothness_deg=10, curvature=0.05,
                             min_size=50)
    assert len(regions) == 2 and sum(len(r) for r in regions) > 0.95 * len(fold)
    on_floor = [np.mean(r < len(floor)) for r in regions]  # the floor's points come first
    assert sorted(on_floor)[0] < 0.03 and sorted(on_floor)[1] > 0.97
    ball = _sphere(3000)
    ball_normals = estimate_normals(ball, 0.03, viewpoint=(0, 0, 0.1))
    whole = region_growing(ball, ball_normals, neighbours=12, smoothness_deg=15, curvature=1.0)
    assert len(whole[0]) == len(ball)


def test_region_growing_drops_regions_outside_the_size_limits():
    points = np.concatenate([_plane(10), _plane(10) + np.array([5.0, 0, 0])])
    normals = estimate_normals(points, 0.3, viewpoint=(0, 0, 5))
    assert [len(r) for r in region_growing(points, normals, neighbours=8)] == [100, 100]
    assert region_growing(points, normals, neighbours=8, min_size=101) == []
    assert region_growing(np.zeros((0, 3)), normals) == []


def _box_surface(low, high, spacing=0.004):
    """The top and two side faces of an axis-aligned box, seen from -y and -x."""
    (x0, y0, z0), (x1, y1, z1) = low, high

    def u(a, b):
        return np.arange(a, b + 1e-9, spacing)

    top = np.array([(x, y, z1) for x in u(x0, x1) for y in u(y0, y1)])
    front = np.array([(x, y0, z) for x in u(x0, x1) for z in u(z0, z1)])
    side = np.array([(x0, y, z) for y in u(y0, y1) for z in u(z0, z1)])
    return np.concatenate([top, front, side])


def test_a_scene_splits_into_its_table_and_objects():
    from pipeline.segmentation import SceneSpec, segment_scene

    rng = np.random.default_rng(0)
    table = _plane(300, 1.2) + rng.normal(0, 5e-4, (90000, 3))  # 4 mm apart: a scan's voxels
    ball = _sphere(3000, 0.06, (0.2, 0.1, 0.06))
    ball = ball[ball[:, 2] > 0.005]
    box = _box_surface((-0.3, -0.2, 0.0), (-0.2, -0.05, 0.12))
    # Tilt the whole scene, as a camera frame would be: "up" must come from the data.
    angle = np.radians(35)
    cos, sin = np.cos(angle), np.sin(angle)
    tilt = np.array([[1, 0, 0], [0, cos, -sin], [0, sin, cos]])
    scene = np.concatenate([table, ball, box]) @ tilt.T
    segments = segment_scene(scene, SceneSpec(min_object=100), viewpoint=tilt @ [0, -1, 1.5])
    assert abs(segments.up @ (tilt @ [0, 0, 1])) > 0.99
    assert abs(segments.support) < 2e-3  # the table's plane passes through the origin
    assert len(segments.objects) == 2
    for start, size in ((len(table), len(ball)), (len(table) + len(ball), len(box))):
        expected = np.arange(start, start + size)
        iou = max(len(np.intersect1d(o, expected)) / len(np.union1d(o, expected))
                  for o in segments.objects)
        assert iou > 0.85  # the lowest centimetre of an object goes with the table
    assert np.isin(np.arange(len(table)), segments.background).mean() > 0.95
    assert not any(np.isin(o, np.arange(len(table))).any() for o in segments.objects)


def _in_camera_frame(points, pitch_deg=45.0, distance=0.8):
    """World points (z up, the object at the origin) in the optical frame (x right, y down, z
    forward) of a camera `distance` away that looks down at them by `pitch_deg`."""
    cos, sin = np.cos(np.radians(pitch_deg)), np.sin(np.radians(pitch_deg))
    rotation = np.array([[1, 0, 0], [0, -sin, -cos], [0, cos, -sin]])  # rows: x, y, z in world
    return (points - -distance * rotation[2]) @ rotation.T


def test_camera_up_follows_the_optical_frame():
    from pipeline.segmentation import camera_up

    assert np.allclose(camera_up(0), [0, -1, 0])
    assert np.allclose(camera_up(90), [0, 0, -1], atol=1e-12)
    assert np.allclose(_in_camera_frame(np.array([[0, 0, 1.0]])) - _in_camera_frame(
        np.zeros((1, 3))), camera_up(45))


@pytest.mark.parametrize("name", ["ball", "box"])
def test_an_object_cut_out_of_its_scene_is_one_object_with_up_from_the_camera(name):
    from pipeline.segmentation import SceneSpec, segment_scene

    world = (_sphere(3000, 0.05, (0, 0, 0.05)) if name == "ball"
             else _box_surface((-0.05, -0.04, 0.0), (0.05, 0.04, 0.12)))
    points = _in_camera_frame(world)
    segments = segment_scene(points, SceneSpec(min_object=100))
    assert segments.up_from == "camera" and len(segments.background) == 0
    assert np.allclose(segments.up, _in_camera_frame(np.array([[0, 0, 1.0]]))[0]
                       - _in_camera_frame(np.zeros((1, 3)))[0])
    assert [len(o) for o in segments.objects] == [len(points)]
    # A box's faces pass the background test: refused as no support, the largest is a table
    # that carries nothing.
    refused = SceneSpec(min_object=100, no_support="refuse")
    if name == "ball":
        with pytest.raises(InputError, match="no support surface"):
            segment_scene(points, refused)
    else:
        assert segment_scene(points, refused).objects == []


@pytest.mark.parametrize("name", ["ball", "box"])
def test_a_cut_out_object_in_a_world_frame_takes_up_from_its_z_axis(name):
    from pipeline.segmentation import SceneSpec, segment_scene

    world = (_sphere(3000, 0.05, (0, 0, 0.05)) if name == "ball"
             else _box_surface((-0.05, -0.04, 0.0), (0.05, 0.04, 0.12)))
    seen = _in_camera_frame(world)[:, 2] < 0.8  # the half facing the camera
    segments = segment_scene(world[seen], SceneSpec(min_object=100))
    assert segments.up_from == "z_up" and np.allclose(segments.up, [0, 0, 1])
    assert len(segments.objects) == 1 and len(segments.objects[0]) > 0.99 * seen.sum()
    # No sensor position recorded: it is put on the side the surfaces face, as the camera was.
    sight = segments.viewpoint - world[seen].mean(axis=0)
    camera = np.array([0, -0.8, 0.8]) / np.sqrt(2)  # where _in_camera_frame's camera stands
    assert sight @ camera / np.linalg.norm(sight) / np.linalg.norm(camera) > np.cos(np.pi / 4)
    forced = segment_scene(world[seen], SceneSpec(min_object=100, frame="camera"))
    assert forced.up_from != "z_up" and not np.any(forced.viewpoint)  # as before: misread


def test_cloud_frame_reads_the_frame_from_where_the_points_lie():
    from pipeline.segmentation import SENSOR_HALF_FOV_DEG, SENSOR_MIN_RANGE, cloud_frame

    def at(deg):  # points 1 m from the origin, deg off the optical axis
        return np.c_[np.full(100, np.sin(np.radians(deg))), np.zeros(100),
                     np.full(100, np.cos(np.radians(deg)))]

    inside, outside = at(SENSOR_HALF_FOV_DEG - 1), at(SENSOR_HALF_FOV_DEG + 1)
    assert cloud_frame(inside, (0, 0, 0), "auto") == "camera"
    assert cloud_frame(outside, (0, 0, 0), "auto") == "z_up"
    assert cloud_frame(-inside, (0, 0, 0), "auto") == "z_up"  # behind the sensor
    moved = inside + np.array([0, 0, 5])
    assert cloud_frame(moved, (0, 0, 5), "auto") == "camera"  # seen from its viewpoint
    assert cloud_frame(inside * SENSOR_MIN_RANGE * 0.9, (0, 0, 0), "auto") == "z_up"
    assert cloud_frame(outside, (0, 0, 0), "camera") == "camera"
    assert cloud_frame(inside, (0, 0, 0), "z_up") == "z_up"


def test_a_scene_in_a_world_frame_is_seen_from_above_not_from_its_origin_under_the_table():
    from pipeline.segmentation import SceneSpec, segment_scene

    rng = np.random.default_rng(0)
    table = _plane(150, 0.6) + rng.normal(0, 5e-4, (22500, 3))
    ball = _sphere(3000, 0.05, (0.1, 0.0, 0.05))
    ball = ball[(ball[:, 2] > 0.005) & (_in_camera_frame(ball)[:, 2] < 0.8)]
    box = _box_surface((-0.2, -0.1, 0.0), (-0.1, 0.0, 0.12))
    box = box[_in_camera_frame(box)[:, 2] < 0.8 + 0.1]
    scene = np.concatenate([table, ball, box]) + np.array([0.0, 0.0, 0.75])  # origin: the floor
    segments = segment_scene(scene, SceneSpec())
    assert segments.up_from == "plane" and segments.up @ [0, 0, 1] > 0.999
    assert segments.viewpoint[2] > 0.75 + 0.5  # above the table, where a sensor can be
    assert len(segments.objects) == 2
    for start, size in ((len(table), len(ball)), (len(table) + len(ball), len(box))):
        expected = np.arange(start, start + size)
        assert max(len(np.intersect1d(o, expected)) / len(np.union1d(o, expected))
                   for o in segments.objects) > 0.85


def test_an_empty_table_is_a_support_surface_with_no_objects():
    from pipeline.segmentation import SceneSpec, segment_scene

    noise = np.random.default_rng(0).normal(0, 5e-4, (10000, 3))
    table = _in_camera_frame(_plane(100, 0.6) + noise)
    segments = segment_scene(table, SceneSpec())
    assert segments.up_from == "plane" and segments.objects == []
    assert len(segments.background) > 0.95 * len(table)
    # Narrower than support_side: the face of a cut-out object, but one lower than min_height.
    narrow = segment_scene(table, SceneSpec(support_side=0.7))
    assert narrow.up_from == "camera" and narrow.objects == []


@pytest.mark.parametrize("behind", ["wall", "floor"])
def test_the_support_is_the_table_the_objects_rest_on_not_a_larger_wall_or_floor(behind):
    from pipeline.segmentation import SceneSpec, segment_scene

    rng = np.random.default_rng(0)
    table = _plane(150, 0.6) + rng.normal(0, 5e-4, (22500, 3))
    ball = _sphere(3000, 0.05, (0.1, 0.0, 0.05))
    ball = ball[ball[:, 2] > 0.005]
    box = _box_surface((-0.2, -0.1, 0.0), (-0.1, 0.0, 0.12))
    u, v = np.meshgrid(np.arange(-0.6, 0.6, 0.005), np.arange(-0.7, 0.3, 0.005))
    wall = (np.c_[u.ravel(), np.full(u.size, 0.45), v.ravel()] if behind == "wall"
            else np.c_[u.ravel(), v.ravel() - 0.2, np.full(u.size, -0.7)])  # twice the table
    scene = _in_camera_frame(np.concatenate([table, ball, box, wall]), distance=1.0)
    segments = segment_scene(scene, SceneSpec())
    world_up = _in_camera_frame(np.array([[0, 0, 1.0]])) - _in_camera_frame(np.zeros((1, 3)))
    assert segments.up @ world_up[0] > 0.999 and not np.any(segments.viewpoint)
    assert np.isin(np.arange(len(table)), segments.background).mean() > 0.95
    assert len(segments.objects) == 2  # the ball and the box; the wall or floor is none
    for start, size in ((len(table), len(ball)), (len(table) + len(ball), len(box))):
        expected = np.arange(start, start + size)
        assert max(len(np.intersect1d(o, expected)) / len(np.union1d(o, expected))
                   for o in segments.objects) > 0.85


@pytest.mark.parametrize("min_density, objects", [(0.33, 2), (0.0, 1)])
def test_mixed_pixels_between_two_boxes_are_artefacts_not_a_bridge(min_density, objects):
    """Streaks of the mixed pixels a time-of-flight camera gives at a depth edge (points 6 mm
    apart along a line of sight) across the 3 cm between two boxes: dropped, the boxes are two
    objects; kept (min_density=0), they chain the boxes into one."""
    from pipeline.segmentation import SceneSpec, segment_scene

    table = _plane(150, 0.6) + np.random.default_rng(0).normal(0, 5e-4, (22500, 3))
    boxes = [_box_surface((x, -0.05, 0.0), (x + 0.1, 0.05, 0.1)) for x in (-0.1, 0.03)]
    across = np.arange(0.006, 0.03, 0.006)
    streaks = np.concatenate([np.c_[across, np.full(len(across), y), np.full(len(across), z)]
                              for y, z in ((-0.04, 0.03), (0.0, 0.06), (0.04, 0.09))])
    scene = np.concatenate([table, *boxes, streaks])
    segments = segment_scene(scene, SceneSpec(min_density=min_density), (0, -1, 1.5))
    assert len(segments.objects) == objects
    if min_density:  # those over a centimetre from either box have no surface around them
        middle = len(scene) - len(streaks) + np.flatnonzero(abs(streaks[:, 0] - 0.015) < 0.005)
        assert len(middle) == 6 and np.isin(middle, segments.artefacts).all()
        assert np.isin(segments.artefacts, np.arange(len(table))).sum() < 0.01 * len(table)


def test_a_scene_in_millimetres_is_refused_naming_its_units():
    from pipeline.segmentation import SceneSpec, segment_scene

    table = _plane(150, 1.2) + np.random.default_rng(0).normal(0, 5e-4, (22500, 3))
    box = _box_surface((-0.3, -0.2, 0.0), (-0.2, -0.05, 0.12))
    scene = np.concatenate([table, box])
    assert len(segment_scene(scene, SceneSpec(min_object=100), (0, -1, 1.5)).objects) == 1
    with pytest.raises(InputError, match=r"100% of the points have fewer than 3 neighbours within "
                       r"normal_radius=0.01 m \(the cloud spans 1.2e\+03 x .*units=mm"):
        segment_scene(scene * 1000, SceneSpec(min_object=100), (0, -1000, 1500))


def _split(points):
    normals = estimate_normals(points, 0.01, viewpoint=(-1, -1, 1))
    return split_concave(points, normals, tolerance=0.01, min_size=100)


def test_split_concave_separates_a_box_standing_on_a_box():
    bottom = _box_surface((0, 0, 0), (0.2, 0.2, 0.1))
    under_top = (bottom[:, 2] > 0.099) & np.all((bottom[:, :2] > 0.05) & (bottom[:, :2] < 0.15),
                                                axis=1)
    bottom = bottom[~under_top]
    top = _box_surface((0.05, 0.05, 0.1), (0.15, 0.15, 0.2))
    pieces = _split(np.concatenate([bottom, top]))
    assert len(pieces) == 2
    truth = [np.arange(len(bottom)), len(bottom) + np.arange(len(top))]
    for expected in truth:
        assert max(len(np.intersect1d(p, expected)) / len(np.union1d(p, expected))
                   for p in pieces) > 0.9


def test_split_concave_separates_boxes_side_by_side_and_keeps_convex_shapes_whole():
    left = _box_surface((0, 0, 0), (0.1, 0.1, 0.15))
    right = _box_surface((0.1, 0.03, 0), (0.2, 0.13, 0.1))  # set back: a concave corner between
    right = right[right[:, 0] > 0.1]  # its -x face touches the left box
    assert len(_split(np.concatenate([left, right]))) == 2
    assert len(_split(left)) == 1
    angle = np.linspace(np.pi / 2, 2 * np.pi, 120)  # a can's side and top, seen from (-1, -1, 1)
    side = np.array([(0.04 * np.cos(a), 0.04 * np.sin(a), z) for a in angle
                     for z in np.arange(0, 0.12, 0.004)])
    disc = _sphere(800, 1, (0, 0, 0))[:, :2] * 0.04
    can = np.concatenate([side, np.c_[disc, np.full(len(disc), 0.12)]])
    assert len(_split(can)) == 1


def test_a_small_ball_against_a_box_is_an_object_of_its_own():
    """Under min_piece points, but its whole border with the box is a concave crease."""
    from pipeline.io import Cloud, voxel_downsample
    from pipeline.segmentation import SceneSpec, segment_scene
    from shapes.primitives import Primitive
    from shapes.scanner import ScannerSpec, scan

    box = Primitive("cube", np.array([0.2, 0.12, 0.15]), np.eye(3), np.array([0, 0, 0.075]))
    ball = Primitive("sphere", np.full(3, 0.04), np.eye(3), np.array([0.02, -0.081, 0.02]))
    camera = np.array([0.3, -0.8, 0.7])
    view = scan([box.mesh(), ball.mesh()], camera, np.array([0, 0, 0.05]), 0.6,
                np.random.default_rng(0), ScannerSpec(max_rays_across=1000), margin=0.15)
    cloud = voxel_downsample(Cloud(view.points, {"mesh": view.mesh_ids.astype(float)}, camera,
                                   "box and ball"), 0.004)
    mesh = cloud.fields["mesh"].round()
    spec = SceneSpec()
    assert 50 < np.sum(mesh == 2) < spec.min_piece
    objects = segment_scene(cloud.points, spec, camera).objects
    assert len(objects) == 2
    for number, found in zip((1, 2), objects, strict=True):
        assert np.mean(mesh[found] == number) > 0.99
        above = np.flatnonzero((mesh == number) & (cloud.points[:, 2] > 2 * spec.margin))
        assert np.isin(above, found).mean() > 0.9  # the lowest centimetre goes with the table


def test_one_convex_looking_patch_pair_does_not_join_two_objects():
    from pipeline.segmentation import _average_linkage

    # Patches 0 and 1 are one object's faces; patch 2 meets patch 0 in a concave crease (10 of
    # 100 pairs joinable) and patch 1 in a noisy corner that looks convex (12 of 20).
    pairs = np.array([[0, 100, 100], [100, 0, 20], [100, 20, 0]], float)
    joinable = np.array([[0, 100, 10], [100, 0, 12], [10, 12, 0]], float)
    group, group_pairs, group_joinable = _average_linkage(pairs, joinable)
    assert group.tolist() == [0, 0, 1]
    assert group_pairs[0, 1] == 120 and group_joinable[0, 1] == 22
    assert _average_linkage(pairs, np.minimum(pairs, joinable + 50))[0].tolist() == [0, 0, 0]


def test_the_support_plane_is_fitted_to_the_table_not_to_its_normals():
    from pipeline.segmentation import support_plane

    rng = np.random.default_rng(1)
    table = _plane(80, 1.0, z=0.7) + rng.normal(0, 1e-3, (6400, 3))
    bump = _plane(20, 0.2, z=0.75)  # a lump the inlier rounds leave out
    tilted = np.array([np.sin(np.radians(2)), 0, np.cos(np.radians(2))])
    normal, offset = support_plane(np.concatenate([table, bump]), tilted, inlier=0.01)
    assert np.degrees(np.arccos(normal[2])) < 0.2
    assert offset == pytest.approx(0.7, abs=1e-3)
    flipped, _ = support_plane(table, -tilted, inlier=0.01)
    assert flipped[2] < -0.99  # on the side of the `up` given


def _lying_can(centre, radius=0.035, length=0.12, spacing=0.004):
    """The upper half of a can lying along x, its axis at height `radius`."""
    angles = np.arange(0, np.pi, spacing / radius)
    return np.array([(centre[0] + x, centre[1] + radius * np.cos(a), radius + radius * np.sin(a))
                     for x in np.arange(-length / 2, length / 2, spacing) for a in angles])


def test_a_sliver_of_the_table_is_no_object_but_small_and_flat_objects_are():
    from pipeline.segmentation import SceneSpec, segment_scene

    rng = np.random.default_rng(2)
    table = _plane(250, 1.0) + rng.normal(0, 1e-3, (62500, 3))
    sliver = _plane(60, 0.24, z=0.015)[:900]  # a strip 1.5 cm up: noise, a table's raised rim
    sliver[:, 1] = sliver[:, 1] / 5 + 0.4
    cube = _box_surface((-0.3, -0.3, 0.0), (-0.26, -0.26, 0.04))  # 4 cm
    dice = _box_surface((0.3, 0.0, 0.0), (0.33, 0.03, 0.03), spacing=0.005)  # 3 cm: 147 points
    flat_box = _box_surface((0.05, -0.3, 0.0), (0.31, -0.02, 0.05))  # 26 x 28 x 5 cm
    can = _lying_can((-0.2, 0.1))
    at_border = _box_surface((0.38, 0.3, 0.0), (0.5, 0.42, 0.1))  # reaches the table's edge
    objects = [cube, dice, flat_box, can, at_border]
    scene = np.concatenate([table, sliver, *objects])
    segments = segment_scene(scene, SceneSpec(), viewpoint=(0, -1.2, 1.0))
    assert len(segments.objects) == len(objects)
    start = len(table) + len(sliver)
    for points in objects:
        expected = np.arange(start, start + len(points))
        start += len(points)
        # The margin takes each object's lowest centimetre: 29 % of the dice.
        assert max(len(np.intersect1d(o, expected)) / len(expected) for o in segments.objects) > 0.7
    sliver_index = np.arange(len(table), len(table) + len(sliver))
    assert not any(np.isin(o, sliver_index).any() for o in segments.objects)


def _face(x0, x1, y, z1=0.1, spacing=0.004):
    """A vertical face across the view (y fixed), from the table up to z1."""
    return np.array([(x, y, z) for x in np.arange(x0, x1, spacing)
                     for z in np.arange(0.0, z1, spacing)])


def test_join_occluded_mends_an_object_cut_by_one_in_front_and_keeps_neighbours_apart():
    from pipeline.segmentation import join_occluded

    viewpoint = (0.0, 0.0, 0.3)
    left, right = _face(-0.15, -0.045, 1.0), _face(0.045, 0.15, 1.0)  # a box behind...
    post = _face(-0.03, 0.03, 0.8, z1=0.2)  # ...a post hiding the middle of its front face
    points = np.concatenate([left, right, post])
    index = np.split(np.arange(len(points)), np.cumsum([len(left), len(right)]))
    joined = join_occluded(points, [[i] for i in index], viewpoint, 0.01, 0.15, 0.75)
    assert sorted(map(len, joined)) == sorted([len(post), len(left) + len(right)])
    # Without the post the gap lies in the open: two boxes side by side.
    apart = join_occluded(points[:len(left) + len(right)], [[index[0]], [index[1]]], viewpoint,
                          0.01, 0.15, 0.75)
    assert len(apart) == 2
    # Pieces of one cluster (cut at a crease: a stack) are left to the concave split.
    assert len(join_occluded(points, [[index[0], index[1]], [index[2]]], viewpoint,
                             0.01, 0.15, 0.75)) == 3


def test_occluded_pieces_join_in_pairs_narrowest_first():
    from pipeline.segmentation import _join_pairs

    pieces = [np.array([0]), np.array([1]), np.array([2]), np.array([3])]
    # A small piece (2) seen between two whole objects (0, 1) joins the nearer only.
    joined = _join_pairs(pieces, [(0.02, 1, 2), (0.05, 0, 2), (0.07, 0, 3)])
    assert sorted(sorted(p.tolist()) for p in joined) == [[0, 3], [1, 2]]


def _can(centre, radius=0.04, height=0.1, rim=0.02, spacing=0.004):
    """A standing can's top (with `rim` of it lost, as a depth camera loses a depth edge) and its
    whole side up to `rim` below the top, with their outward normals."""
    angles = np.arange(0, 2 * np.pi, spacing / radius)
    heights = np.arange(0.0, height - rim, spacing)
    side = np.array([(radius * np.cos(a), radius * np.sin(a), z) for a in angles for z in heights])
    grid = np.arange(-radius, radius, spacing)
    top = np.array([(x, y, height) for x in grid for y in grid
                    if np.hypot(x, y) <= radius - rim / 2])
    side_normals = np.c_[side[:, :2] / radius, np.zeros(len(side))]
    top_normals = np.tile([0.0, 0.0, 1.0], (len(top), 1))
    return [side + centre, top + centre], [side_normals, top_normals]


def test_join_convex_mends_a_can_whose_rim_was_lost_and_keeps_two_cans_apart():
    from pipeline.segmentation import Normals, join_convex

    pieces, normals = zip(*(_can(centre) for centre in ([0, -0.05, 0], [0, 0.05, 0])),
                          strict=True)
    points = np.concatenate([p for can in pieces for p in can])
    vectors = np.concatenate([n for can in normals for n in can])
    sizes = [len(p) for can in pieces for p in can]
    index = np.split(np.arange(len(points)), np.cumsum(sizes)[:-1])
    scene = Normals(vectors, np.zeros(len(points)))
    # The sides 2 cm apart face each other (a concave fold); each top folds outward to its side.
    joined = join_convex(points, scene, index, 0.01, 0.04, 0.6)
    assert sorted(map(len, joined)) == sorted([sizes[0] + sizes[1], sizes[2] + sizes[3]])
    # No join beyond convex_gap: the lost rim here is 2.2 cm wide.
    assert len(join_convex(points, scene, index, 0.01, 0.015, 0.6)) == 4


def test_a_scene_scanned_at_1_cm_is_segmented_over_neighbourhoods_scaled_to_it():
    from pipeline.io import Cloud
    from pipeline.scene import PipelineSpec, segment

    spacing, viewpoint = 0.01, np.array([0.0, -1.0, 1.5])
    table = _plane(120, 1.2) + np.random.default_rng(0).normal(0, 5e-4, (14400, 3))
    ball = _sphere(450, 0.06, (0.2, 0.1, 0.06))  # about 1 cm apart
    seen = np.einsum("ij,ij->i", ball - [0.2, 0.1, 0.06], viewpoint - ball) > 0
    ball = ball[seen & (ball[:, 2] > 0.005)]
    box = _box_surface((-0.3, -0.2, 0.0), (-0.2, -0.05, 0.12), spacing)
    points = np.concatenate([table, ball, box])
    cloud = Cloud(points, {"source": np.arange(len(points))}, viewpoint)
    truths = [np.arange(len(table), len(table) + len(ball)),
              np.arange(len(table) + len(ball), len(points))]

    def best_iou(segmented, truth):
        source = segmented.cloud.fields["source"]  # the downsampling keeps each point here
        return max((len(np.intersect1d(source[o], truth)) / len(np.union1d(source[o], truth))
                    for o in segmented.segments.objects), default=0.0)

    scaled = segment(cloud, PipelineSpec())
    assert 0.009 < scaled.spacing < 0.0105 and scaled.length_scale == pytest.approx(2.5, abs=0.2)
    assert len(scaled.segments.objects) == 2
    assert all(best_iou(scaled, truth) > 0.7 for truth in truths)  # the lowest rows: the table's
    # At the Kinect preset's own lengths neither object is found.
    kept = segment(cloud, PipelineSpec(scale_to_spacing=False))
    assert kept.length_scale == 1.0 and all(best_iou(kept, truth) < 0.5 for truth in truths)


def _in_lines(points, gap=0.016, along=0.004, axis=2, width=0.0015):
    """The points of a dense surface on lines `gap` apart across `axis` (their height, for a
    lidar's), thinned to one per `along` on each line."""
    on_line = np.abs(points[:, axis] / gap - np.round(points[:, axis] / gap)) * gap < width / 2
    lined = points[on_line]
    cells = np.round(np.c_[lined / along, np.round(lined[:, axis] / gap)]).astype(int)
    return lined[np.unique(cells, axis=0, return_index=True)[1]]


def test_point_spacing_is_each_points_share_of_the_surface_even_when_the_scan_is_in_lines():
    from scipy.spatial import cKDTree

    grid = _plane(101, 1.0)  # 1 cm apart
    assert point_spacing(grid) == pytest.approx(0.0089, abs=3e-4)
    lines = _in_lines(_plane(501, 1.0), axis=1)  # 1.6 cm between lines, 4 mm along them
    nearest = np.median(cKDTree(lines).query(lines, k=2)[0][:, 1])
    assert nearest == pytest.approx(0.004, abs=3e-4)
    assert 0.007 < point_spacing(lines) < 0.011  # each point has 4 x 16 mm: 8 mm squared


def test_a_scene_scanned_in_lines_1_6_cm_apart_is_segmented_over_neighbourhoods_scaled_to_it(
        monkeypatch):
    from pipeline import segmentation
    from pipeline.io import Cloud
    from pipeline.scene import PipelineSpec, segment

    viewpoint = np.array([0.0, -1.0, 1.0])
    table = _in_lines(_plane(601, 1.2), axis=1)
    ball = _sphere(20000, 0.06, (0.2, 0.1, 0.06))
    seen = np.einsum("ij,ij->i", ball - [0.2, 0.1, 0.06], viewpoint - ball) > 0
    ball = _in_lines(ball[seen & (ball[:, 2] > 0.005)])
    box = _in_lines(_box_surface((-0.3, -0.2, 0.0), (-0.2, -0.05, 0.12), 0.002))
    # One line cut off (an object's top seen at a slant spreads its lines farther apart).
    line = np.c_[np.arange(-0.3, -0.2, 0.004), np.full(25, -0.12), np.full(25, 0.15)]
    points = np.concatenate([table, ball, box, line])
    cloud = Cloud(points, {"source": np.arange(len(points))}, viewpoint)
    truths = [np.arange(len(table), len(table) + len(ball)),
              np.arange(len(table) + len(ball), len(points) - len(line))]

    def best_iou(segmented, truth):
        source = segmented.cloud.fields["source"]
        return max((len(np.intersect1d(source[o], truth)) / len(np.union1d(source[o], truth))
                    for o in segmented.segments.objects), default=0.0)

    scaled = segment(cloud, PipelineSpec())
    assert scaled.length_scale > 1.8
    assert len(scaled.segments.objects) == 2  # the line is no object...
    assert all(best_iou(scaled, truth) > 0.7 for truth in truths)
    monkeypatch.setattr(segmentation, "LINE_WIDTH", 0.0)
    assert len(segment(cloud, PipelineSpec()).segments.objects) == 3  # ...though a cluster
    kept = segment(cloud, PipelineSpec(scale_to_spacing=False))  # normals over 1 cm: one line
    assert all(best_iou(kept, truth) < 0.5 for truth in truths)
