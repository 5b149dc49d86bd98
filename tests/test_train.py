"""train.py as a user runs it: tiny runs, a sweep, two devices, bad input."""

import json
import os

import pytest

from tests.helpers import REPO, run_script

pytestmark = pytest.mark.slow  # train.py in subprocesses


def _train(tmp_path, *overrides, env=None, flags=()):
    return run_script(REPO / "train.py", *flags, "experiment=smoke",
                      f"data.cache={tmp_path}/cache", *overrides, cwd=tmp_path, env=env)


def test_a_smoke_run_prints_its_results(tmp_path):
    result = _train(tmp_path, f"hydra.run.dir={tmp_path}/run")
    assert result.returncode == 0, result.stderr
    assert "test accuracy" in result.stdout and "true \\ predicted" in result.stdout
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["epochs"] == 1
    assert (tmp_path / "run" / ".hydra" / "config.yaml").is_file()


def test_a_pointnet_smoke_run_trains_on_the_generated_points(tmp_path):
    result = _train(tmp_path, f"hydra.run.dir={tmp_path}/run", "model=pointnet",
                    "model.points=64", "model.shared=[16,32]", "model.head=[16]")
    assert result.returncode == 0, result.stderr
    assert "test accuracy" in result.stdout
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["epochs"] == 1 and metrics["train_samples_per_s"] > 0
    [cache] = (tmp_path / "cache").iterdir()
    assert (cache / "train_points.npz").is_file()
    assert (tmp_path / "run" / "checkpoints" / "best").is_dir()


def test_training_is_data_parallel_over_local_devices(tmp_path):
    env = os.environ | {"XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    result = _train(tmp_path, f"hydra.run.dir={tmp_path}/run", env=env)
    assert result.returncode == 0, result.stderr
    assert "2 device(s)" in result.stdout
    odd = _train(tmp_path, f"hydra.run.dir={tmp_path}/odd", "train.batch_size=15", env=env)
    assert odd.returncode != 0
    assert "train.batch_size=15 must be a positive multiple of the 2 devices" in odd.stderr


@pytest.mark.parametrize(("overrides", "message"), [
    (["model=dgcnn"], "error: In 'train': Could not find 'model/dgcnn'; Available options in "
                      "'model': "),
    (["optim.name=rmsprop"], "error: unknown optimizer 'rmsprop'"),
    (["train.resume=true"], "error: train.resume: no checkpoint in"),
    (["train.resume=maybe"], "error: train.resume=maybe must be true, false or auto"),
    (["data.dir=/nonexistent"], "error: /nonexistent is not a complete dataset"),
])
def test_bad_input_stops_with_a_clear_error(tmp_path, overrides, message):
    result = _train(tmp_path, f"hydra.run.dir={tmp_path}/run", *overrides)
    assert result.returncode != 0
    assert message in result.stderr
    assert not (tmp_path / "run" / "metrics.json").exists()


def test_a_truncated_checkpoint_is_one_line_naming_it(tmp_path):
    assert _train(tmp_path, f"hydra.run.dir={tmp_path}/run").returncode == 0
    # A finished run kept as it is (train.resume=auto) still names a bad setting.
    kept = _train(tmp_path, f"hydra.run.dir={tmp_path}/run", "train.resume=auto",
                  "optim.name=rmsprop")
    assert kept.returncode != 0 and "error: unknown optimizer 'rmsprop'" in kept.stderr
    last = tmp_path / "run" / "checkpoints" / "last"
    damaged = max((p for p in last.rglob("*") if p.is_file()), key=lambda p: p.stat().st_size)
    os.truncate(damaged, damaged.stat().st_size // 2)
    result = _train(tmp_path, f"hydra.run.dir={tmp_path}/run", "train.epochs=2",
                    "train.resume=true")
    assert result.returncode == 1
    assert len(result.stderr.strip().splitlines()) < 5, result.stderr
    assert f"error: {last}" in result.stderr


def test_a_study_started_again_runs_only_its_unfinished_jobs(tmp_path):
    sweep = tmp_path / "study"
    study = ("study=architectures", f"hydra.sweep.dir={sweep}", "seed=0", "model=thesis,voxnet",
             "train.epochs=2")
    first = _train(tmp_path, *study, flags=("-m",))
    assert first.returncode == 0, first.stderr
    assert sorted(p.name for p in sweep.iterdir() if p.is_dir()) == [
        f"experiment=smoke,model={m},seed=0,train.epochs=2" for m in ("thesis", "voxnet")]
    thesis, voxnet = (sweep / f"experiment=smoke,model={m},seed=0,train.epochs=2"
                      for m in ("thesis", "voxnet"))
    kept = (thesis / "metrics.json").read_text()
    (voxnet / "metrics.json").unlink()  # as a job killed after its last epoch leaves it
    again = _train(tmp_path, *study, flags=("-m",))
    assert again.returncode == 0, again.stderr
    assert f"{thesis} finished earlier" in again.stdout
    assert f"resuming {voxnet} after epoch 2" in again.stdout
    assert (thesis / "metrics.json").read_text() == kept
    assert json.loads((voxnet / "metrics.json").read_text())["epochs"] == 2
