"""python -m pipeline as a user runs it: a folder with a good scene and bad ones."""

import json

import numpy as np

from pipeline.io import write_ply
from tests.helpers import run_module
from tests.pipeline.test_segmentation import _box_surface, _plane, _sphere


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
    (scenes / "broken.pcd").write_text("not a cloud")
    (scenes / "nan.xyz").write_text("nan nan nan\n")
    result = run_module("pipeline", f"input={scenes}", f"hydra.run.dir={tmp_path}/run",
                        cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    good = json.loads((tmp_path / "run" / "table" / "result.json").read_text())
    assert len(good["objects"]) == 2
    for item in good["objects"]:
        assert {"id", "n_points", "class", "confidence", "probabilities", "iterations",
                "recovery", "parts", "primitive", "grasp"} <= set(item)
        named = {"cube": "size", "cylinder": "length", "cone": "half_angle_deg", "sphere": "radius"}
        assert named[item["primitive"]["kind"]] in item["primitive"]
    assert {"up", "background", "timings_s"} <= set(good)
    for name in ("segments.ply", "primitives.ply", "grasps.ply", "preview.png"):
        assert (tmp_path / "run" / "table" / name).stat().st_size > 0
    for name, reason in (("broken", "no points could be read"), ("nan", "NaN or infinite")):
        bad = json.loads((tmp_path / "run" / name / "result.json").read_text())
        assert reason in bad["error"] and bad["objects"] == []


def test_input_is_required(tmp_path):
    result = run_module("pipeline", cwd=tmp_path)
    assert result.returncode != 0 and "error: input=PATH is required" in result.stderr
