"""Manifests, matching and metrics on hand-made cases with known answers."""

import numpy as np
import pytest

from evaluation.labels import object_points, parse_labels, read_manifest
from evaluation.metrics import (
    confusion,
    grasp_metrics,
    match,
    object_metrics,
    per_class,
)
from pipeline.io import Cloud
from shapes import CLASSES, InputError


def test_labels_are_all_or_an_inclusive_range():
    assert parse_labels("all") is None
    assert parse_labels("20-29") == (20, 29)
    for bad in ("", "20", "29-20", "a-b", "-5-3"):
        with pytest.raises(InputError, match="labels must be"):
            parse_labels(bad)


def test_a_manifest_keeps_good_rows_and_names_each_bad_one(tmp_path):
    manifest = tmp_path / "manifest.csv"
    manifest.write_text("cloud,labels,class,note\n"
                        "a.pcd,20-29,cube,boxes\n"
                        "b.pcd,all,other,bowl\n"
                        "c.pcd,9-1,cube,\n"
                        "d.pcd,all,pyramid,\n"
                        ",all,cube,\n")
    read = read_manifest(manifest)
    objects, problems = read.objects, read.problems
    assert [(o.cloud.name, o.labels, o.kind) for o in objects] == [
        ("a.pcd", (20, 29), "cube"), ("b.pcd", None, "other")]
    assert objects[0].cloud == tmp_path / "a.pcd" and objects[1].labels_text == "all"
    assert len(problems) == 3
    assert "manifest.csv:4" in problems[0] and "LO <= HI" in problems[0]
    assert "unknown class 'pyramid'" in problems[1] and "empty cloud" in problems[2]
    (tmp_path / "wrong.csv").write_text("file,class\nx.pcd,cube\n")
    with pytest.raises(InputError, match="no column cloud, labels"):
        read_manifest(tmp_path / "wrong.csv")
    with pytest.raises(InputError, match="does not exist"):
        read_manifest(tmp_path / "missing.csv")


def test_object_points_cut_by_label_range():
    cloud = Cloud(np.zeros((6, 3)), {"label": np.array([1, 20, 25, 29, 30, 0])}, source="s.pcd")
    assert object_points(cloud, (20, 29)).tolist() == [1, 2, 3]
    assert object_points(cloud, None).tolist() == list(range(6))
    with pytest.raises(InputError, match="no point has a label in 40-49"):
        object_points(cloud, (40, 49))
    with pytest.raises(InputError, match="no per-point 'label' field"):
        object_points(Cloud(np.zeros((2, 3)), source="x.pcd"), (1, 2))


def test_matching_counts_found_over_and_under_segmented_objects():
    truth = [np.arange(0, 100), np.arange(100, 200), np.arange(200, 300), np.arange(300, 400)]
    found = [np.arange(0, 90),                 # object 0, IoU 0.9
             np.arange(100, 300),              # objects 1 and 2 merged: IoU 0.5 with each
             np.arange(300, 333), np.arange(333, 366), np.arange(366, 400)]  # 3 in 3 pieces
    result = match(found, truth)
    assert result.found_of.tolist() == [0, 1, -1, -1]  # the merge counts for one of its two
    assert np.allclose(result.iou, [0.9, 0.5, 0.5, 0.34])
    assert result.recall == 0.5
    assert result.under == 1 and result.over == 1
    empty = match([], truth)
    assert empty.found_of.tolist() == [-1] * 4 and empty.recall == 0


def test_an_object_the_scan_never_saw_is_not_found():
    truth = [np.arange(0, 100), np.array([], int)]  # the second hidden behind the first
    result = match([np.arange(0, 100)], truth)
    assert result.found_of.tolist() == [0, -1] and result.under == 0


def test_confusion_and_per_class_figures():
    true = ["cube", "cube", "cylinder", "sphere", "cone", "other"]
    predicted = ["cube", "cylinder", "cylinder", "sphere", "unknown", "cube"]
    matrix = confusion(true, predicted)
    assert matrix.tolist() == [[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]
    figures = per_class(matrix)
    assert figures["cube"] == {"precision": 1.0, "recall": 0.5, "f1": pytest.approx(2 / 3),
                               "n": 2}
    assert figures["cylinder"]["precision"] == 0.5 and figures["cylinder"]["recall"] == 1.0
    assert figures["cone"]["n"] == 0 and np.isnan(figures["cone"]["recall"])


def _row(true, pred, confidence=0.9):
    probabilities = {c: 0.0 for c in CLASSES} | ({pred: confidence} if pred in CLASSES else {})
    return {"true": true, "pred": pred, "confidence": confidence, "recovery": pred == "unknown",
            **probabilities}


def test_object_metrics_count_rejections_of_other_and_false_ones_of_the_four():
    rows = [_row("cube", "cube"), _row("cube", "unknown", 0.99), _row("sphere", "sphere"),
            _row("cone", "cylinder"), _row("other", "unknown", 1.0), _row("other", "cylinder"),
            _row("other", "unknown", 0.5), _row("other", "cube", 0.6)]
    metrics = object_metrics(rows)
    assert metrics["n"] == 4 and metrics["accuracy"] == 0.5 and metrics["recovery"] == 1
    assert metrics["false_rejection"] == 0.25
    assert metrics["other"] == {"n": 4, "recovery": 2, "rejected": 0.5,
                                "mean_confidence": pytest.approx(0.75)}
    alone = object_metrics([_row("cube", "cube")])
    assert alone["false_rejection"] == 0 and alone["other"]["n"] == 0
    assert np.isnan(alone["other"]["rejected"])


def test_the_wilson_interval_of_a_rate():
    from evaluation.metrics import wilson_interval

    low, high = wilson_interval(45, 50)
    assert np.isclose(low, 0.7864, atol=1e-3) and np.isclose(high, 0.9565, atol=1e-3)
    assert abs(wilson_interval(0, 10)[0]) < 1e-12 and wilson_interval(10, 10)[1] > 0.999
    assert all(np.isnan(wilson_interval(0, 0)))


def test_grasp_metrics_count_accepted_objects_and_proposals_that_passed():
    def row(grasp, proposed, tried=1, pads=""):
        return {"grasp": grasp, "proposed": proposed, "tried": tried, "pads": pads}

    rows = [row("accepted", "passed", 1, "seen+edge"), row("accepted", "approach_blocked", 3,
            "seen+seen"), row("no_surface_under_pad", "no_surface_under_pad", 30),
            row("too_wide", "", 0), row("missed", "", 0)]
    grasps = grasp_metrics(rows)
    assert grasps["accepted"] == 2 / 5 and grasps["n_proposed"] == 3
    assert grasps["proposed_passed"] == 1 / 3 and grasps["proposed_accepted"] == 2 / 3
    assert grasps["proposed_failed"] == {"approach_blocked": 1, "no_surface_under_pad": 1}
    assert grasps["no_grasp"] == {"missed": 1, "no_surface_under_pad": 1, "too_wide": 1}
    assert grasps["pads"] == {"seen+edge": 1, "seen+seen": 1} and grasps["tried_mean"] == 2
