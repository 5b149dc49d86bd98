"""The study comparison's pieces on hand-made rows: per-class recall, mean +- std summaries,
an earlier comparison's rows kept, and its settings checked before anything is measured."""

import pytest

from evaluation.comparison import (
    StudySpec,
    curves,
    earlier_rows,
    mean_std,
    merged,
    recalls,
    summary_table,
    varying_keys,
    with_keys,
)
from evaluation.report import write_csv
from shapes import InputError


def test_recall_of_each_class_comes_from_its_row_of_the_confusion_matrix():
    confusion = [[9, 1, 0, 0], [0, 4, 0, 0], [2, 0, 2, 0], [0, 0, 0, 0]]
    assert recalls(confusion, ["cube", "cylinder", "cone", "sphere"]) == {
        "recall_cube": 0.9, "recall_cylinder": 1.0, "recall_cone": 0.5, "recall_sphere": None}
    with_other = recalls([[1, 0, 0, 0, 1]] * 5, ["cube", "cylinder", "cone", "sphere", "other"])
    assert "recall_other" not in with_other and with_other["recall_cube"] == 0.5


def test_mean_and_spread_are_over_the_numbers_only_accuracies_in_percent():
    assert mean_std([0.9, 0.8, None], "test_accuracy") == "85.0 +- 5.0"
    assert mean_std([0.9], "real_accuracy") == "90.0"
    assert mean_std([0.91, 0.95], "open_set_auroc") == "0.930 +- 0.020"
    assert mean_std([120.0, 140.0], "train_samples_per_s") == "130 +- 10"
    assert mean_std([972134, 972134], "parameters") == "972,134"
    assert mean_std([None, float("nan")], "test_accuracy") == ""


def test_the_summary_groups_runs_by_the_swept_value_over_their_seeds():
    rows = [{"run": str(i), "overrides": "", "model": model, "seed": str(seed),
             "status": "ok", "test_accuracy": accuracy, "recall_cube": accuracy}
            for i, (model, seed, accuracy) in enumerate(
                [("thesis", 0, 0.9), ("thesis", 1, 0.8), ("voxnet", 0, 0.7)])]
    rows.append({"run": "3", "overrides": "", "model": "voxnet", "seed": "1", "status": "failed"})
    assert varying_keys(rows) == ["model", "seed"]
    table = summary_table(rows, "model", [], real=False)
    assert "| thesis | 2 | 85.0 +- 5.0 |" in table
    assert "| voxnet | 1 | 70.0 |" in table  # the failed run is not counted


COLUMNS = ["run", "status", "splits.train", "seed", "val_accuracy", "test_accuracy",
           "time_to_target_s", "real_accuracy", "parameters", "recall_cube"]


def test_an_earlier_comparison_reads_back_as_the_rows_that_made_it(tmp_path):
    rows = [{"run": "seed=0,splits.train=750", "status": "ok", "splits.train": "750",
             "seed": "0", "val_accuracy": 0.84, "test_accuracy": 0.8, "time_to_target_s": None,
             "real_accuracy": 0.83, "parameters": 972134, "recall_cube": 0.74},
            {"run": "seed=1,splits.train=750", "status": "failed: no metrics.json",
             "splits.train": "750", "seed": "1"}]
    write_csv(tmp_path / "comparison.csv", rows, COLUMNS)
    read, keys = earlier_rows(tmp_path / "comparison.csv")
    assert keys == ["splits.train", "seed"]
    assert read[0] == rows[0] | {"overrides": "splits.train=750 seed=0"}
    assert read[1]["status"] == "failed: no metrics.json" and read[1]["test_accuracy"] is None
    assert summary_table(read, "splits.train", ["real_accuracy"], real=False).count("| 750 | 1 |")


def test_a_run_of_this_comparison_replaces_its_earlier_row_and_new_runs_follow():
    earlier = [{"run": "a", "test_accuracy": 0.1}, {"run": "b", "test_accuracy": 0.2}]
    rows = [{"run": "c", "test_accuracy": 0.9}, {"run": "a", "test_accuracy": 0.5}]
    assert merged(earlier, rows) == [{"run": "a", "test_accuracy": 0.5},
                                     {"run": "b", "test_accuracy": 0.2},
                                     {"run": "c", "test_accuracy": 0.9}]


def test_a_numeric_key_gives_a_curve_per_measured_metric_in_the_order_of_its_values():
    rows = [{"splits.train": "12000", "test_accuracy": 0.98, "real_accuracy": 0.95},
            {"splits.train": "750", "test_accuracy": 0.80, "real_accuracy": None},
            {"splits.train": "750", "test_accuracy": 0.84, "real_accuracy": 0.85}]
    lines = curves(rows, "splits.train")
    assert list(lines) == ["test_accuracy", "real_accuracy"]  # no run has corruption_accuracy
    assert lines["test_accuracy"] == [(750.0, pytest.approx(0.82), pytest.approx(0.02), 2),
                                      (12000.0, 0.98, 0.0, 1)]
    assert lines["real_accuracy"][0] == (750.0, 0.85, 0.0, 1)
    assert curves([{"model": "thesis", "test_accuracy": 0.9}], "model") is None


def test_a_run_alone_in_its_sweep_takes_the_earlier_comparisons_keys_from_its_overrides():
    row = {"run": "seed=2,splits.train=12000", "overrides": "", "status": "ok"}
    overrides = {"study": "dataset_size", "seed": "2", "splits.train": "12000"}
    assert with_keys(row, overrides, ["splits.train", "seed"]) == row | {
        "splits.train": "12000", "seed": "2", "overrides": "splits.train=12000 seed=2"}


@pytest.mark.parametrize(("text", "message"), [
    (None, "no such file"),
    ("model,accuracy\nthesis,0.9\n", "not a comparison.csv"),
    ("run,status,seed,val_accuracy\n0,ok,0,high\n", "run 0: could not convert string"),
    (b"\xff\xfe\x00run", "not a CSV file"),
])
def test_a_bad_earlier_comparison_is_named(tmp_path, text, message):
    path = tmp_path / "comparison.csv"
    if isinstance(text, str):
        path.write_text(text)
    elif text is not None:
        path.write_bytes(text)
    with pytest.raises(InputError, match=f"earlier={path}: {message}"):
        earlier_rows(path)


@pytest.mark.parametrize(("settings", "message"), [
    ({"corruption_size": -1}, "study.corruption_size=-1 must be 0 or an integer >= 2"),
    ({"open_set_size": 1}, "study.open_set_size=1 must be 0 or an integer >= 2"),
    ({"open_set_score": "entropy"}, "study.open_set_score='entropy' is not a score"),
    ({"corruption_families": []}, "study.corruption_families is empty"),
    ({"corruption_families": ["fog"]},
     "study.corruption_families: unknown corruption family 'fog'"),
    ({"baselines": [""]}, "study.baselines: '' is not a classifier's name"),
    ({"corruptions": 10}, "unknown key study.corruptions"),
])
def test_bad_study_settings_are_named(settings, message):
    with pytest.raises(InputError, match=message):
        StudySpec.from_config(settings)
