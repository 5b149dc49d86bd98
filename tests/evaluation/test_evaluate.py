"""evaluate.py as a user runs it: generated data, a split file, real objects, bad input."""

import json

import pytest

from shapes.dataset import write_dataset
from tests.helpers import REPO, run_script

pytestmark = pytest.mark.slow  # evaluate.py in subprocesses

EVALUATE = REPO / "evaluate.py"
REAL = REPO.parent / "shared" / "real"
SMALL = ("synthetic.test_size=40", "synthetic.scenes=1", "calibration_size=100")


def _evaluate(tmp_path, *overrides):
    run = tmp_path / "run"
    result = run_script(EVALUATE, *overrides, f"hydra.run.dir={run}", cwd=tmp_path)
    return result, run


def test_with_no_data_it_scores_generated_shapes_and_scenes(tmp_path):
    result, run = _evaluate(tmp_path, *SMALL)
    assert result.returncode == 0, result.stderr
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["test"]["n"] == 40 and metrics["test"]["accuracy"] >= 0.8
    assert sum(map(sum, metrics["test"]["confusion"])) == 40
    scenes = metrics["scenes"]
    assert scenes["n_scenes"] == 1 and scenes["n_objects"] == 3
    assert scenes["detection_recall"] >= 2 / 3
    assert 0.5 < metrics["calibration"]["temperature"] == metrics["temperature"] < 2
    assert {"jax", "flax", "numpy"} <= set(metrics["versions"])
    assert "objects" not in metrics
    for name in ("report.md", "confusion.csv", "confusion.md", "confusion_test.png",
                 "reliability.png", "scenes.csv"):
        assert (run / name).stat().st_size > 0
    assert "Synthetic test split" in (run / "report.md").read_text()
    assert "test: accuracy" in result.stdout


def test_a_split_file_is_scored_as_given(tmp_path, small_spec):
    write_dataset(small_spec, tmp_path / "data")
    result, run = _evaluate(tmp_path, f"test={tmp_path}/data/test.npz", "calibrate=false")
    assert result.returncode == 0, result.stderr
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["test"]["n"] == 8 and metrics["test"]["sources"] == [
        f"{tmp_path}/data/test.npz"]
    assert "scenes" not in metrics and "calibration" not in metrics
    stored = json.loads((REPO / "model/pretrained/default/calibration.json").read_text())
    assert metrics["temperature"] == stored["temperature"]  # not refitted: the shipped one
    confusion = (run / "confusion.csv").read_text().splitlines()
    assert confusion[0] == "set,true,cube,cylinder,cone,sphere" and len(confusion) == 5


def test_bad_arguments_get_one_line_errors(tmp_path):
    result, run = _evaluate(tmp_path, "test=data.txt", "calibrate=false")
    assert result.returncode == 1 and "error: test=data.txt: expected a split file" in \
        result.stderr
    assert not (run / "metrics.json").exists()
    result, _ = _evaluate(tmp_path, "real=missing.csv", "calibrate=false")
    assert result.returncode == 1 and "error: manifest missing.csv does not exist" in \
        result.stderr
    result, _ = _evaluate(tmp_path, "+scene.typo=1", "calibrate=false")
    assert result.returncode == 1 and "unknown key scene.typo" in result.stderr
    result, _ = _evaluate(tmp_path, "synthetic.seed=-1")
    assert result.returncode == 1 and result.stderr.strip().splitlines() == [
        "error: synthetic.seed must be >= 0, got -1"]
    result, _ = _evaluate(tmp_path, "synthetic.scenes=abc")
    assert result.returncode == 1 and result.stderr.strip().splitlines() == [
        "error: synthetic.scenes must be an integer, got 'abc'"]
    result, _ = _evaluate(tmp_path, "scene.camera_pitch_deg=120")
    assert result.returncode == 1 and result.stderr.strip().splitlines() == [
        "error: scene.camera_pitch_deg must lie in [0, 90] degrees, got 120"]


def test_metrics_are_strict_json_when_there_is_nothing_to_score(tmp_path):
    manifest = tmp_path / "manifest.csv"
    manifest.write_text("cloud,labels,class,note\n")
    result, run = _evaluate(tmp_path, f"real={manifest}", "calibrate=false")
    assert result.returncode == 0, result.stderr

    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    metrics = json.loads((run / "metrics.json").read_text(), parse_constant=refuse)
    assert metrics["objects"]["n"] == 0 and metrics["objects"]["accuracy"] is None


@pytest.mark.skipif(not (REAL / "manifest.csv").is_file(),
                    reason=f"the real scans are not beside the project ({REAL})")
def test_real_objects_and_scenes_from_a_manifest(tmp_path):
    manifest = tmp_path / "manifest.csv"
    manifest.write_text("cloud,labels,class,note\n"
                        f"{REAL}/mosd/learn/learn0.pcd,20-29,cube,boxes\n"
                        f"{REAL}/mosd/learn/learn0.pcd,30-39,cube,boxes\n"
                        f"{REAL}/mosd/learn/learn6.pcd,90-99,cube,no such label\n"
                        f"{REAL}/mosd/learn/learn12.pcd,20-29,cube,\n"
                        f"{REAL}/mosd/learn/learn12.pcd,30-39,pyramid,a bad row\n"
                        f"{REAL}/objects/suturo_teabox.pcd,all,cube,single view\n"
                        f"{REAL}/mosd/learn/learn33.pcd,40-49,other,bowl\n"
                        "missing.pcd,all,cube,\n"
                        f"{REAL}/objects/suturo_teabox.pcd,all,pyramid,\n")
    result, run = _evaluate(tmp_path, f"real={manifest}", "calibrate=false")
    assert result.returncode == 0, result.stderr
    metrics = json.loads((run / "metrics.json").read_text())
    objects = metrics["objects"]
    assert objects["n"] == 4 and objects["accuracy"] >= 3 / 4
    assert objects["other"]["n"] == 1
    assert objects["per_class"]["cube"]["n"] == 4
    scenes = metrics["scenes"]
    assert scenes["n_scenes"] == 2 and scenes["n_objects"] == 3  # learn0's two, learn33's bowl
    assert scenes["detection_recall"] >= 2 / 3
    problems = "\n".join(metrics["problems"])
    # A scene whose truth is incomplete is not scored (learn6, learn12), never scored without it.
    for reason in ("learn6.pcd: scene not evaluated: ", "no point has a label in 90-99",
                   "missing.pcd does not exist", "unknown class 'pyramid'",
                   "learn12.pcd: scene not evaluated: a manifest row of it is bad"):
        assert reason in problems
    rows = (run / "objects.csv").read_text().splitlines()
    assert rows[0].startswith("cloud,labels,true,pred,confidence,cube,cylinder,cone,sphere")
    assert len(rows) == 1 + 5
    assert "## Not evaluated" in (run / "report.md").read_text()
    assert "learn0 20-29" in (run / "confidences.md").read_text()


@pytest.mark.skipif(not (REAL / "manifest.csv").is_file(),
                    reason=f"the real scans are not beside the project ({REAL})")
def test_objects_the_rejector_refuses_are_predicted_unknown(tmp_path):
    from model.openset import Rejector

    manifest = tmp_path / "manifest.csv"
    manifest.write_text("cloud,labels,class,note\n"
                        f"{REAL}/objects/suturo_teabox.pcd,all,cube,single view\n"
                        f"{REAL}/mosd/learn/learn33.pcd,40-49,other,bowl\n")
    # No probability reaches 1.5: every cloud, whole or in parts, is refused.
    refuse_all = Rejector("max_softmax", 1.5, 0.05, symmetric=True).save(tmp_path)
    result, run = _evaluate(tmp_path, f"real={manifest}", f"rejector={refuse_all}",
                            "calibrate=false")
    assert result.returncode == 0, result.stderr
    objects = json.loads((run / "metrics.json").read_text())["objects"]
    assert objects["false_rejection"] == 1.0
    assert objects["other"]["n"] == 1 and objects["other"]["rejected"] == 1.0
    rows = (run / "objects.csv").read_text().splitlines()
    assert "rejected,score" in rows[0]
    assert all(",unknown," in row and ",True," in row for row in rows[1:])
