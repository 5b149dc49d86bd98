"""Generated tabletop scenes: resting poses, no overlaps, contacts, the spec's mix, the CLI."""

import json
from dataclasses import replace

import numpy as np
import pytest

from shapes import InputError
from shapes.scenes import SceneSpec, main, make_scene
from tests.helpers import run_module

UP = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def scenes():
    return [make_scene(np.random.default_rng(seed)) for seed in range(20)]


def _signed_distance(primitive, points):
    """Of points to the primitive's mesh, < 0 inside (Open3D, independent of the generator)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(*primitive.mesh())
    return scene.compute_signed_distance(points.astype(np.float32)).numpy()


def _gap(a, b, rng):
    """The least distance between two primitives' surfaces, from their vertices and dense samples
    (inf when their bounding spheres are apart)."""
    radius = [np.linalg.norm(p.mesh()[0] - p.translation, axis=1).max() for p in (a, b)]
    if np.linalg.norm(a.translation - b.translation) > sum(radius) + 0.01:
        return np.inf
    a_points, b_points = (np.r_[p.sample_surface(10000, rng), p.mesh()[0]] for p in (a, b))
    return min(_signed_distance(b, a_points).min(), _signed_distance(a, b_points).min())


@pytest.mark.slow  # the 20 scenes of the fixture: 4-6 s
def test_every_object_rests_on_the_table_and_none_overlap(scenes):
    rng = np.random.default_rng(0)
    for scene in scenes:
        for i, a in enumerate(scene.primitives):
            assert abs(a.mesh()[0][:, 2].min()) < 1e-3
            for b in scene.primitives[i + 1:]:
                assert _gap(a, b, rng) > -1e-3


@pytest.mark.slow  # the 20 scenes of the fixture: 4-6 s
def test_each_pose_is_a_resting_pose_of_its_kind(scenes):
    seen = set()
    for scene in scenes:
        for primitive, pose in zip(scene.primitives, scene.poses, strict=True):
            seen.add((primitive.kind, pose))
            axis = primitive.rotation[:, 2]
            vertical = np.abs(primitive.rotation.T @ UP)  # |cos| of each local axis to up
            assert pose in ("standing", "lying") or (pose, primitive.kind) == ("tipped", "cube")
            if primitive.kind == "sphere":
                assert pose == "standing"
            elif pose == "tipped":  # a box leaning: its longest axis tilted 15-35 degrees
                tilt = np.degrees(np.arccos(vertical[np.argmax(primitive.dims)]))
                assert 15 - 1e-6 <= tilt <= 35 + 1e-6
                assert np.isclose(vertical.min(), 0, atol=1e-9)  # on an edge, not a corner
            elif primitive.kind == "cube":  # on a face: one axis vertical, the longest if standing
                assert np.isclose(vertical.max(), 1)
                assert (np.argmax(vertical) == np.argmax(primitive.dims)) == (pose == "standing") \
                    or np.ptp(primitive.dims) < 1e-9
            elif primitive.kind == "cylinder":
                assert np.isclose(abs(axis @ UP), 1.0 if pose == "standing" else 0.0, atol=1e-9)
            elif pose == "standing":  # a cone on its base, apex up
                assert np.isclose(axis @ UP, 1.0)
            else:  # a cone on its slant: the apex and the base's lowest point on the table
                apex = primitive.translation + axis * primitive.dims[2] / 2
                assert abs(apex[2]) < 1e-3 and axis @ UP < 0
    assert {("cylinder", "lying"), ("cube", "lying"), ("cone", "lying")} <= seen
    assert ("cube", "tipped") in seen


@pytest.mark.slow  # the 20 scenes of the fixture: 4-6 s
def test_tipped_and_touching_objects_are_against_their_neighbour(scenes):
    rng = np.random.default_rng(1)
    touching = 0
    for scene in scenes:
        for primitive, pose, other in zip(scene.primitives, scene.poses, scene.touches,
                                          strict=True):
            assert (other is not None) or pose != "tipped"
            if other is not None:
                touching += 1
                gap = _gap(primitive, scene.primitives[other], rng)
                assert -1e-3 < gap < (1e-3 if pose == "tipped" else 3e-3 + 1e-3)
    assert touching >= 10


@pytest.mark.slow  # the 20 scenes of the fixture: 4-6 s
def test_counts_poses_and_sizes_follow_the_default_spec(scenes):
    counts = [len(scene.primitives) for scene in scenes]
    assert set(counts) <= {1, 2, 3, 4, 5} and {1, 5} <= set(counts)

    def share(kinds, pose):
        poses = [drawn for scene in scenes
                 for p, drawn in zip(scene.primitives, scene.poses, strict=True) if p.kind in kinds]
        return poses.count(pose) / len(poses)

    # Cylinders and cones cannot lean: they stand and lie 0.5 : 0.3 (here 31 of them).
    assert abs(share(("cylinder", "cone"), "lying") - 0.3 / 0.8) < 0.2
    # A box leans only on a neighbour standing on a face; without one it rests on its own.
    assert 0.05 <= share(("cube",), "tipped") <= 0.3
    assert abs(share(("cube",), "lying") - 0.3) < 0.15
    kinds = {p.kind for scene in scenes for p in scene.primitives}
    assert kinds == {"cube", "cylinder", "cone", "sphere"}
    dims = [p.dims for scene in scenes for p in scene.primitives]
    # Wider than the gripper opens (0.15 m) on every side, on some sides, and grippable.
    assert any(d.min() > 0.15 for d in dims)
    assert any(d.max() > 0.15 > d.min() for d in dims)
    assert any(d.max() < 0.15 for d in dims)


@pytest.mark.slow  # the 20 scenes of the fixture: 4-6 s
def test_every_point_is_labelled_with_the_object_it_lies_on(scenes):
    for scene in scenes[:5]:
        assert len(scene.cameras) == 1 and scene.noise_model in ("quadratic", "lateral")
        assert set(np.unique(scene.object_id)) <= set(range(len(scene.primitives) + 1))
        for number, primitive in enumerate(scene.primitives, start=1):
            on = scene.points[scene.object_id == number]
            if len(on):
                assert np.median(primitive.surface_distance(on)) < 0.005
        floor = scene.points[scene.object_id == 0]
        assert np.median(np.abs(floor[:, 2])) < 0.005


def test_the_spec_fixes_counts_poses_and_views():
    spec = SceneSpec(objects=2, classes=("cylinder",), poses={"lying": 1.0}, views=3,
                     touching=1.0)
    scene = make_scene(np.random.default_rng(3), spec)
    assert len(scene.primitives) == 2 and scene.poses == ["lying", "lying"]
    assert scene.touches == [None, 0] and len(scene.cameras) == 3
    assert all(abs(p.rotation[2, 2]) < 1e-9 for p in scene.primitives)  # axes horizontal


@pytest.mark.parametrize(("change", "message"), [
    ({"objects": 0}, "^objects must be"),
    ({"objects": (4, 2)}, "^objects must be"),
    ({"objects": "ab"}, "^objects must be .*got 'ab'"),
    ({"objects": (1.5, 3)}, "^objects must be"),
    ({"classes": ("pyramid",)}, "^classes must be some of"),
    ({"views": 0}, "^views must be an integer >= 1"),
    ({"poses": {"upside_down": 1.0}}, "^poses has an unknown pose 'upside_down'"),
    ({"poses": {"standing": 0.0}}, "^poses weights must be >= 0 and not all zero"),
    ({"touching": 1.5}, "^touching must be a probability"),
    ({"contact_gap": (0.003, 0.001)}, "^contact_gap must be a range"),
    ({"lean_deg": (10.0, 95.0)}, "^lean_deg must be a range"),
    ({"noise_models": ("sonar",)}, "^noise_models must be a list of"),
])
def test_a_bad_spec_is_refused_in_one_line(change, message):
    with pytest.raises(InputError, match=message) as error:
        replace(SceneSpec(), **change)
    assert "\n" not in str(error.value)


def test_boxes_lean_on_a_box_standing_on_a_face():
    spec = SceneSpec(objects=3, classes=("cube",), poses={"tipped": 1.0})
    scene = make_scene(np.random.default_rng(5), spec)
    # The first has nothing to lean on; the others lean on it, never on a leaning box.
    assert scene.poses[0] == "standing" and scene.poses.count("tipped") >= 1
    for pose, other in zip(scene.poses, scene.touches, strict=True):
        assert (other is not None and scene.poses[other] != "tipped") == (pose == "tipped")


def test_a_crowded_area_is_refused():
    with pytest.raises(InputError, match=r"could not place [12] objects"):
        make_scene(np.random.default_rng(0), SceneSpec(objects=(1, 2), area=0.02))


def test_the_command_writes_a_cloud_the_pipeline_reads_and_the_truth(tmp_path):
    from pipeline.io import read_cloud

    result = run_module("shapes.scenes", f"out={tmp_path / 'demo'}", "seed=4", "objects=3",
                        cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "of 3 objects" in result.stdout
    truth = json.loads((tmp_path / "demo" / "truth.json").read_text())
    cloud = read_cloud(tmp_path / "demo" / "scene.pcd")
    scene = make_scene(np.random.default_rng(4), SceneSpec(objects=3))
    np.testing.assert_allclose(cloud.points, scene.points, atol=1e-5)
    np.testing.assert_array_equal(cloud.fields["object_id"], scene.object_id)
    np.testing.assert_allclose(cloud.viewpoint, truth["cameras"][0], atol=1e-6)
    assert [o["id"] for o in truth["objects"]] == [1, 2, 3]
    for record, primitive, pose in zip(truth["objects"], scene.primitives, scene.poses,
                                       strict=True):
        assert record["kind"] == primitive.kind and record["pose"] == pose
        np.testing.assert_allclose(record["rotation"], primitive.rotation)
        np.testing.assert_allclose(record["translation"], primitive.translation)
    assert sorted(p.name for p in (tmp_path / "demo").iterdir()) == ["scene.pcd", "truth.json"]


def test_a_bad_argument_exits_1_with_one_line(tmp_path):
    result = run_module("shapes.scenes", f"out={tmp_path}", "seed=x", cwd=tmp_path)
    assert result.returncode == 1
    assert result.stderr.strip() == "error: seed must be an integer, got 'x'"


@pytest.mark.parametrize(("arguments", "message"), [
    (["seed=1"], "error: out=DIR is required"),
    (["out=d", "bogus=1"], "error: unknown argument 'bogus=1'"),
    (["out=d", "objects"], "error: unknown argument 'objects'"),
    (["out=d", "objects=0"], "error: objects must be >= 1, got 0"),
    (["out=d", "seed=-2"], "error: seed must be >= 0, got -2"),
])
def test_bad_arguments_are_named(arguments, message):
    with pytest.raises(SystemExit) as exit_:
        main(arguments)
    assert str(exit_.value.code).startswith(message) and "\n" not in str(exit_.value.code)
