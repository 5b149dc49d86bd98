"""python -m pipeline as a user runs it: a folder with a good scene and bad ones, wrong config
values; and how its scenes' folders are named."""

import json
from pathlib import Path

import numpy as np
import pytest

from pipeline.__main__ import safe_name, scene_folder, scene_names
from pipeline.io import write_ply
from shapes import InputError
from tests.helpers import run_module
from tests.pipeline.test_segmentation import _box_surface, _in_camera_frame, _plane, _sphere


@pytest.mark.slow
def test_a_folder_of_scenes_gives_a_result_per_scene(tmp_path):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    rng = np.random.default_rng(0)
    table = _plane(150, 1.2) + rng.normal(0, 5e-4, (22500, 3))
    ball = _sphere(3000, 0.06, (0.2, 0.1, 0.06))
    box = _box_surface((-0.3, -0.2, 0.0), (-0.2, -0.05, 0.12))
    # The camera frame: the sensor at the origin looking down at the table 1 m away.
    scene = np.concatenate([table, ball[ball[:, 2] > 0.005], box]) + np.array([0, 0.8, -0.8])
    write_ply(scenes / "table.ply", scene)
    ball = _in_camera_frame(_sphere(3000, 0.05, (0, 0, 0.05)))
    centre = _in_camera_frame(np.array([[0, 0, 0.05]]))
    seen = np.sum((ball - centre) * ball, axis=1) < 0
    write_ply(scenes / "cutout.ply", ball[seen])
    # The same view in a world frame (z up, the ball at its origin), where no camera could be.
    write_ply(scenes / "world.ply", _sphere(3000, 0.05, (0, 0, 0.05))[seen])
    (scenes / "table.xyz").write_text("nan nan nan\n")  # the same stem: a folder of its own
    (scenes / "broken.pcd").write_text("not a cloud")
    for name in ("...pcd", "..pcd"):  # stems `..` and `.`: still folders inside the run
        (scenes / name).write_text("not a cloud")
    run = tmp_path / "run"
    result = run_module("pipeline", f"input={scenes}", f"hydra.run.dir={run}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[-1] == "7 scenes: 3 done, 4 failed"
    assert "cutout: sphere" in result.stdout and "(no support surface: up from the camera)" in \
        result.stdout
    assert "world: sphere" in result.stdout and "(no support surface: up is the cloud's z axis)" \
        in result.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "scenes"]
    assert sorted(p.name for p in run.iterdir() if p.name != ".hydra") == [
        "broken", "cutout", "scene_pcd", "scene_pcd_2", "table_ply", "table_xyz", "world"]
    good = json.loads((run / "table_ply" / "result.json").read_text())
    assert len(good["objects"]) == 2
    for item in good["objects"]:
        assert {"id", "n_points", "class", "confidence", "probabilities", "iterations",
                "recovery", "rejected", "score", "parts", "primitive", "grasp"} <= set(item)
        named = {"cube": "size", "cylinder": "length", "cone": "half_angle_deg", "sphere": "radius"}
        assert named[item["primitive"]["kind"]] in item["primitive"]
    assert {"up", "background", "timings_s"} <= set(good) and good["up_from"] == "plane"
    cutout = json.loads((run / "cutout" / "result.json").read_text())
    assert cutout["up_from"] == "camera" and len(cutout["objects"]) == 1
    world = json.loads((run / "world" / "result.json").read_text())
    assert world["up_from"] == "z_up" and world["up"] == [0, 0, 1]
    for name in ("segments.ply", "primitives.ply", "grasps.ply", "preview.png", "scene.html"):
        assert (run / "table_ply" / name).stat().st_size > 0
    for name, reason in (("broken", "no points could be read"), ("table_xyz", "NaN or infinite"),
                         ("scene_pcd", "no points could be read")):
        bad = json.loads((run / name / "result.json").read_text())
        assert reason in bad["error"] and bad["objects"] == []
        assert sorted(p.name for p in (run / name).iterdir()) == ["result.json"]


@pytest.mark.slow
def test_a_run_with_no_scene_done_fails(tmp_path):
    (tmp_path / "broken.pcd").write_text("not a cloud")
    result = run_module("pipeline", f"input={tmp_path / 'broken.pcd'}",
                        f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert result.returncode == 1
    assert result.stdout.splitlines()[-1] == "1 scene: 0 done, 1 failed"
    assert result.stderr.strip() == "error: no scene was done"
    assert (tmp_path / "run" / "broken" / "result.json").is_file()


@pytest.mark.parametrize("override, message", [
    ("scene.tolerance=0", "scene.tolerance must be > 0, got 0"),
    ("voxel_size=abc", "voxel_size must be a number, got 'abc'"),
    ("merge=maybe", "merge must be true or false, got 'maybe'"),
    ("units=inch", "units must be one of m, cm, mm, got 'inch'"),
    ("scene.no_support=guess", "scene.no_support must be one of cutout, refuse, got 'guess'"),
    ("scene.frame=y_up", "scene.frame must be one of auto, camera, z_up, got 'y_up'"),
    ("scene.typo=1", "Could not override 'scene.typo'; To append to your config use "
                     "+scene.typo=1; Key 'typo' is not in struct"),
    ("lengths=metric", "In 'scene_pipeline/default': Could not find 'lengths/metric'; "
                       "Available options in 'lengths': kinect, laser"),
])
@pytest.mark.slow
def test_a_wrong_config_value_stops_the_run_before_its_first_scene(tmp_path, override, message):
    (tmp_path / "scene.xyz").write_text("0 0 0\n1 0 0\n0 1 0\n")
    result = run_module("pipeline", f"input={tmp_path / 'scene.xyz'}", override,
                        f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert result.returncode == 1
    assert result.stderr.strip() == f"error: {message}"  # one line, no traceback
    assert not (tmp_path / "run" / "scene").exists()


def test_scene_folder_names_are_safe():
    assert [safe_name(n) for n in ("..", ".", "", ".hydra", "a/b\\c d", "v1+v2")] == [
        "scene", "scene", "scene", "hydra", "a_b_c_d", "v1+v2"]
    assert len(safe_name("x" * 300)) == 100


def test_every_scene_gets_a_folder_of_its_own():
    groups = [[Path(n)] for n in ("s.pcd", "s.xyz", "S.ply", "...pcd", "..pcd", "a b.ply",
                                  "a_b.ply", "a_b_ply.xyz", "../../up.pcd")]
    assert scene_names(groups) == ["s_pcd", "s_xyz", "S_ply", "scene_pcd", "scene_pcd_2",
                                   "a_b_ply", "a_b_ply_2", "a_b_ply_3", "up"]
    assert scene_names([[Path("v1.pcd"), Path("v2.pcd")]]) == ["v1+v2"]


def test_a_scene_folder_lies_inside_the_run_folder(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    assert scene_folder(run, "s") == run.resolve() / "s"
    (run / "out").symlink_to(tmp_path)
    for name in ("out", ".."):
        with pytest.raises(InputError, match="outside the run folder"):
            scene_folder(run, name)


@pytest.mark.slow
def test_input_is_required(tmp_path):
    result = run_module("pipeline", cwd=tmp_path)
    assert result.returncode != 0 and "error: input=PATH is required" in result.stderr
