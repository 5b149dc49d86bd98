"""Sweeps as users run them: a 2 x 2 multirun through joblib, its comparison, a failed job, a
study preset, and a sweep through a real (single-node) SLURM cluster."""

import csv

import pytest
import yaml

from tests.helpers import REPO, run_script

pytestmark = pytest.mark.slow  # sweeps of training jobs, a SLURM cluster


def _sweep(tmp_path, name, *overrides):
    return run_script(REPO / "train.py", "-m", "experiment=smoke", f"data.cache={tmp_path}/cache",
                      f"hydra.sweep.dir={tmp_path}/{name}", *overrides, cwd=tmp_path)


def _compare(tmp_path, sweep, *overrides, name="cmp"):
    return run_script(REPO / "evaluate.py", f"sweep={sweep}", f"hydra.run.dir={tmp_path}/{name}",
                      *overrides, cwd=tmp_path)


@pytest.fixture(scope="module")
def joblib_sweep(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("joblib")
    result = _sweep(tmp_path, "sweep", "model=thesis,voxnet", "proportions=thesis,uniform",
                    "hydra/launcher=joblib")
    return tmp_path, result


def test_a_joblib_sweep_runs_jobs_side_by_side_each_in_its_folder(joblib_sweep):
    tmp_path, result = joblib_sweep
    assert result.returncode == 0, result.stderr
    assert "Joblib.Parallel(n_jobs=-1" in result.stdout + result.stderr
    assert result.stdout.count("thread(s)") == 4  # each job capped to its share of the cores
    runs = sorted((tmp_path / "sweep").glob("*/metrics.json"))
    assert len(runs) == 4
    for run in runs:
        assert (run.parent / "tb").is_dir() and (run.parent / "checkpoints" / "best").is_dir()


def test_the_comparison_has_a_row_per_run_and_a_figure_per_axis(joblib_sweep):
    tmp_path, _ = joblib_sweep
    result = _compare(tmp_path, tmp_path / "sweep")
    assert result.returncode == 0, result.stderr
    lines = (tmp_path / "cmp" / "comparison.csv").read_text().splitlines()
    assert len(lines) == 5
    rows = list(csv.DictReader(lines))
    assert {(r["model"], r["proportions"]) for r in rows} == {
        ("thesis", "thesis"), ("thesis", "uniform"), ("voxnet", "thesis"), ("voxnet", "uniform")}
    assert all(r["status"] == "ok" and 0 <= float(r["test_accuracy"]) <= 1 for r in rows)
    for name in ("by_model.png", "by_proportions.png", "comparison.md"):
        assert (tmp_path / "cmp" / name).stat().st_size > 0
    report = (tmp_path / "cmp" / "report.md").read_text()
    assert report.count("true \\ predicted") == 4


def test_a_comparison_keeps_an_earlier_ones_rows_of_runs_it_lacks(joblib_sweep):
    tmp_path, _ = joblib_sweep
    assert _compare(tmp_path, tmp_path / "sweep").returncode == 0
    lines = (tmp_path / "cmp" / "comparison.csv").read_text().splitlines()
    gone = lines[1].split(",")
    gone[0:4] = ["9", "ok", "pointnet", "uniform"]  # a run whose folder is not here
    earlier = tmp_path / "earlier.csv"
    earlier.write_text("\n".join([*lines[:2], ",".join(gone)]) + "\n")
    result = _compare(tmp_path, tmp_path / "sweep", f"earlier={earlier}", name="kept")
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader((tmp_path / "kept" / "comparison.csv").open()))
    assert [r["run"] for r in rows] == ["0", "9", "1", "2", "3"]
    assert rows[0] == next(csv.DictReader(lines))  # measured again, the same
    assert (rows[1]["model"], rows[1]["test_accuracy"]) == ("pointnet", gone[5])
    assert "| pointnet | 1 |" in (tmp_path / "kept" / "comparison.md").read_text()


def test_a_study_comparison_measures_each_run_once_beside_the_geometric_baseline(joblib_sweep):
    tmp_path, _ = joblib_sweep
    study = ("study.corruption_size=2", "study.corruption_families=[dropout]",
             "study.open_set_size=8", "study.open_set_per_family=2",
             "study.baselines=[geometric,default]")
    result = _compare(tmp_path, tmp_path / "sweep", *study, name="study")
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader((tmp_path / "study" / "comparison.csv").open()))
    runs, [baseline, shipped] = rows[:4], rows[4:]
    for row in runs:
        assert 0 <= float(row["corruption_accuracy"]) <= 1
        assert 0 <= float(row["open_set_auroc"]) <= 1
        assert int(row["parameters"]) > 1000
    assert (baseline["run"], baseline["model"], baseline["proportions"]) == ("geometric",) * 3
    assert float(baseline["test_accuracy"]) > 0.5  # fitted shapes need no training
    assert baseline["open_set_auroc"] == "" and baseline["parameters"] == ""
    assert shipped["run"] == "default" and float(shipped["test_accuracy"]) > 0.9
    assert 0 <= float(shipped["open_set_auroc"]) <= 1 and int(shipped["parameters"]) > 1000
    summary = (tmp_path / "study" / "comparison.md").read_text()
    assert "### By model" in summary and "### By proportions" in summary
    assert "| geometric | 1 |" in summary
    kept = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "study" / "measures").iterdir()}
    assert len(kept) == 6
    again = _compare(tmp_path, tmp_path / "sweep", *study, name="study")
    assert again.returncode == 0, again.stderr
    assert kept == {p.name: p.stat().st_mtime_ns
                    for p in (tmp_path / "study" / "measures").iterdir()}
    assert list(csv.DictReader((tmp_path / "study" / "comparison.csv").open())) == rows


def test_a_failed_job_is_listed_with_its_reason(tmp_path):
    result = _sweep(tmp_path, "sweep", "optim.name=adam,rmsprop")
    assert result.returncode != 0  # the second job stops the sweep
    compared = _compare(tmp_path, tmp_path / "sweep")
    assert compared.returncode == 0, compared.stderr
    rows = list(csv.DictReader((tmp_path / "cmp" / "comparison.csv").open()))
    assert [(r["optim.name"], r["status"].split(":")[0]) for r in rows] == [
        ("adam", "ok"), ("rmsprop", "failed")]
    assert "unknown optimizer 'rmsprop'" in rows[1]["status"]
    assert rows[1]["test_accuracy"] == ""


def test_a_study_preset_sweeps_its_axis(tmp_path):
    result = _sweep(tmp_path, "sweep", "study=resolution", "hydra.sweeper.params.seed=0")
    assert result.returncode == 0, result.stderr
    sizes = []
    for run in (tmp_path / "sweep").glob("*/metrics.json"):
        overrides = yaml.safe_load((run.parent / ".hydra" / "overrides.yaml").read_text())
        sizes += [int(o.split("=")[1]) for o in overrides if o.startswith("voxel.size=")]
    assert sorted(sizes) == [20, 30, 40]


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    from tests.slurm_cluster import Cluster, Unavailable

    try:
        cluster = Cluster(tmp_path_factory.mktemp("slurm"))
    except Unavailable as reason:
        pytest.skip(f"no SLURM cluster: {reason}")
    yield cluster
    cluster.stop()


def test_a_sweep_runs_on_a_slurm_cluster_unchanged(slurm, tmp_path):
    result = run_script(REPO / "train.py", "-m", "hydra/launcher=slurm", "experiment=smoke",
                        "seed=0,1", "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=2",
                        f"data.cache={tmp_path}/cache", f"hydra.sweep.dir={tmp_path}/sweep",
                        cwd=tmp_path, env=slurm.env)
    assert result.returncode == 0, result.stderr
    assert "Submitit 'slurm' sweep output dir" in result.stdout + result.stderr
    assert len(list((tmp_path / "sweep").glob("*/metrics.json"))) == 2
    (script,) = (tmp_path / "sweep" / ".submitit").glob("*/*_submission.sh")
    assert "#SBATCH --array=0-1" in script.read_text()
    results = list((tmp_path / "sweep" / ".submitit").glob("*/*_result.pkl"))
    assert len(results) == 2  # written by the jobs slurmd ran
