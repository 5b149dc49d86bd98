"""The grasp benchmark: its baselines on hand-made clouds, its tables on hand-made trials, and
one tiny run end to end."""

import csv
from dataclasses import replace

import numpy as np
import pytest

from tests.helpers import compose_config, run_module

pytest.importorskip("mujoco", reason="the grasp benchmark needs the sim extra (mujoco)")

from benchmarks.grasp_sim import closure_agreement, rates, summary_line
from graspsim.proposals import random_antipodal, recovery_grasp
from graspsim.trial import TrialSpec
from pipeline.grasping import Gripper
from shapes.scenes import SceneSpec
from shapes.settings import build


def _sphere_points(radius=0.03, count=2000, seed=0):
    points = np.random.default_rng(seed).normal(size=(count, 3))
    return radius * points / np.linalg.norm(points, axis=1, keepdims=True) + [0, 0, radius]


def test_a_random_antipodal_pair_on_a_sphere_is_in_range_and_antipodal():
    grasp = random_antipodal(_sphere_points(), (0.0, 0.0, 2.0), np.random.default_rng(1),
                             Gripper())
    assert Gripper().min_width <= grasp.width <= Gripper().max_width
    direction = (grasp.points[1] - grasp.points[0]) / grasp.width
    cone = np.cos(np.arctan(Gripper().friction))
    assert -(grasp.normals[0] @ direction) >= cone and grasp.normals[1] @ direction >= cone


def test_no_pair_fits_an_opening_smaller_than_every_distance():
    two = np.array([[0.0, 0, 0], [0.3, 0, 0], [0.6, 0, 0]])
    assert random_antipodal(two, (0, 0, 1), np.random.default_rng(0), Gripper()) is None


def test_the_recovery_grasp_grips_the_points_box_across_a_level_side():
    # Three distinct extents: with two equal, the moment-of-inertia frame would be any rotation
    # about the third axis, chosen by the CPU's float rounding.
    grasp = recovery_grasp(_sphere_points(0.03) * [1, 2, 1.5], Gripper())
    assert min(abs(grasp.width - 0.06), abs(grasp.width - 0.12)) < 0.005
    # Level within the tilt 2000 points leave in the frame (its major axis 2.7 deg off level):
    # which of the two level sides is gripped differs between CPUs (AVX2 or AVX-512).
    line = grasp.points[1] - grasp.points[0]
    assert abs(line[2]) / np.linalg.norm(line) < np.sin(np.radians(5))


def _row(method, success, closure, kind="cube"):
    return {"method": method, "success": success, "force_closure": closure, "kind": kind,
            "graspable": True,
            "pose": "standing", "reason": "" if success else "slipped"}


def test_rates_give_each_method_its_success_and_interval():
    rows = [_row("pipeline", s, s) for s in (True, True, True, False)]
    rows += [_row(m, True, True) for m in ("oracle", "random", "recovery")]
    figures = rates(rows)
    assert figures["pipeline"]["success"] == 0.75 and figures["pipeline"]["n"] == 4
    assert figures["pipeline"]["low"] < 0.75 < figures["pipeline"]["high"]
    assert summary_line(rows) == ("grasp_success=0.7500 oracle_success=1.0000 "
                                  "random_success=1.0000 n=4")


def test_closure_agreement_counts_predictions_against_outcomes():
    rows = [_row("pipeline", True, True), _row("pipeline", False, True),
            _row("pipeline", False, False), {**_row("pipeline", False, ""), "reason": "no_grasp"}]
    agreement = closure_agreement(rows)
    assert agreement["n"] == 3 and agreement["closure"] == 2
    assert agreement["success_if_closure"] == 0.5 and agreement["success_if_not"] == 0.0
    assert np.isclose(agreement["agreement"], 2 / 3)


@pytest.mark.slow
def test_one_scene_end_to_end(tmp_path):
    done = run_module("benchmarks.grasp_sim", "scenes=1", "seed=3", "pictures=2",
                      f"hydra.run.dir={tmp_path}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    last = done.stdout.strip().splitlines()[-1]
    assert last.startswith("grasp_success=") and " n=" in last
    assert {"trials.csv", "table.md", "grasp_sim.json"} <= {p.name for p in tmp_path.iterdir()}
    with (tmp_path / "trials.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    objects = {row["object"] for row in rows}
    assert len(rows) == 4 * len(objects)  # four methods per object
    graspable = {row["object"] for row in rows if row["graspable"] == "True"}
    assert len(graspable) == int(last.rsplit("n=", 1)[1])


def test_the_config_is_the_trial_and_tabletop_defaults_and_takes_their_overrides():
    default = compose_config("grasp_sim")
    wet = compose_config("grasp_sim", "trial.friction=0.2", "tabletop.objects=3",
                         "tabletop.scanner.pixel_pitch_mrad=8")
    assert build(TrialSpec, default.trial, "trial") == TrialSpec()
    assert build(SceneSpec, default.tabletop, "tabletop") == SceneSpec()
    assert build(TrialSpec, wet.trial, "trial") == replace(TrialSpec(), friction=0.2)
    # A sparser camera keeps the rest of the tabletop's own (0.8-1.2 m away, not the generator's).
    sparse = replace(SceneSpec().scanner, pixel_pitch_mrad=8.0)
    assert build(SceneSpec, wet.tabletop, "tabletop") == replace(SceneSpec(), objects=3,
                                                                 scanner=sparse)


@pytest.mark.parametrize(("override", "message"), [
    ("trial.friction=-1", "error: trial.friction must be > 0, got -1"),
    ("seed=-1", "error: seed must be >= 0, got -1"),
    ("pictures=-1", "error: pictures must be >= 0, got -1"),
    ("sensor=guessed", "error: sensor must be one of recorded, unrecorded, got 'guessed'"),
    ("tabletop.objects=0", "error: tabletop.objects must be a count >= 1 or a range "
                           "1 <= low <= high, got 0"),
    ("tabletop.scanner.pixel_pitch_mrad=0", "error: tabletop.scanner.max_rays_across must be "
                                            ">= 2 and pixel_pitch_mrad > 0"),
    ("tabletop.scanner=5", "error: tabletop.scanner must be a mapping, got 5"),
])
def test_a_bad_seed_trial_or_tabletop_value_is_one_line(tmp_path, override, message):
    done = run_module("benchmarks.grasp_sim", "scenes=1", override,
                      f"hydra.run.dir={tmp_path}", cwd=tmp_path)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [message]
