"""The open-set benchmark on tiny sizes with the shipped checkpoint."""

import numpy as np
import pytest

from benchmarks.open_set import summary_line, table
from evaluation.open_set import (
    default_scores,
    measure,
    negative_grids,
    trained_families,
    variant_families,
)
from model.inference import Classifier
from shapes.dataset import DatasetSpec
from tests.helpers import run_module


def test_families_trained_on_come_from_the_recipe():
    assert trained_families({"dataset": {"proportions": {"cube": 1}}}) == set()
    record = {"dataset": {"proportions": {"cube": 1, "other": 2}, "negatives": ["torus", "bowl"]}}
    assert trained_families(record) == {"torus", "bowl"}
    # An ensemble's members are trained on the four; its gate, on the negatives it names.
    gated = {"dataset": {"proportions": {"cube": 1}}, "gate": record}
    assert trained_families(gated) == {"torus", "bowl"}


def test_a_family_a_recipe_draws_as_a_class_is_none_of_its_negatives():
    assert variant_families({"dataset": {"variants": None}}) == set()
    gate = {"dataset": {"proportions": {"cube": 1, "other": 1}, "negatives": ["torus"],
                        "variants": {"cylinder": {"cup": 0.25}, "cube": {"tray": 0.1}}}}
    assert variant_families({"dataset": {"proportions": {"cube": 1}}, "gate": gate}) == {
        "cup", "tray"}


def test_each_familys_shapes_come_from_a_stream_of_their_own():
    recipe = DatasetSpec(splits={"test": 3}).to_config()
    tubes = negative_grids(recipe, "tube", 3, 0)
    assert tubes.shape == (3, 30, 30, 30) and tubes.any(axis=(1, 2, 3)).all()
    assert (negative_grids(recipe, "tube", 3, 0) == tubes).all()
    assert not (negative_grids(recipe, "tube", 3, 1) == tubes).all()
    assert not (negative_grids(recipe, "tray", 3, 0) == tubes).all()


@pytest.mark.slow
def test_every_family_is_measured_against_the_four_classes():
    classifier = Classifier("default", rejector=None)
    # The shipped checkpoint is an ensemble with a gate: no energy score; the gate's not_other
    # first, the members' disagreement (model.inference.Classifier) and the primitives' fit
    assert default_scores(classifier) == ["not_other", "max_softmax", "mahalanobis",
                                          "mutual_information", "fit"]
    results = measure(classifier, "default", ["not_other", "mutual_information", "not_other+fit"],
                      0.1, 24, 6, ["bowl", "tetrahedron"], 0, np.zeros((0, 30, 30, 30), np.uint8))
    for row in results.values():
        assert set(row["families"]) == {"bowl", "tetrahedron"}
        for figures in row["families"].values():
            # The gate was trained on every family: none is held out.
            assert not figures["held_out"] and 0 <= figures["auroc"] <= 1
            assert 0 <= figures["rejected"] <= 1
            # The threshold rejecting 10 % of the test's four classes lies above the fitted one
            # when that rejects fewer of them, and so rejects at least as many negatives.
            at_target, fitted = figures["rejected_at_target"], figures["rejected"]
            assert at_target >= fitted if row["false_rejection"] <= 0.1 else at_target <= fitted
        assert 0 <= row["false_rejection"] <= 0.5
        assert row["heldout_auroc"] is None
    # The gate rejects what it was trained on; the four nets' disagreement hardly any of it.
    rejected = {name: sum(f["rejected"] for f in row["families"].values())
                for name, row in results.items()}
    assert rejected["not_other"] >= 1.0 > rejected["mutual_information"]
    assert "| tetrahedron | no |" in table(results, 0.1)
    assert "not_other at 10%" in table(results, 0.1)
    assert summary_line(results).startswith("heldout_auroc=none")


@pytest.mark.parametrize(("setting", "message"), [
    ("clean=maybe", "clean must be true or false, got 'maybe'"),
    ("size=1", "size must be an integer >= 2, got 1"),
    ("seed=abc", "seed must be an integer, got 'abc'"),
    ("target=1.5", r"target must lie strictly between 0 and 1, got 1.5"),
    ("scores=[not_other+entropy]", "unknown score 'entropy'"),
])
def test_bad_settings_stop_with_one_line(tmp_path, setting, message):
    done = run_module("benchmarks.open_set", setting, f"hydra.run.dir={tmp_path}", cwd=tmp_path)
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith(f"error: {message}")
    assert not list(tmp_path.glob("*.md"))  # nothing half-written
