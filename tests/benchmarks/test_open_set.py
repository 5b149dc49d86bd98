"""The open-set benchmark on tiny sizes with the shipped checkpoint."""

import numpy as np
import pytest

from benchmarks.open_set import summary_line, table
from evaluation.open_set import default_scores, measure, trained_families
from model.inference import Classifier


def test_families_trained_on_come_from_the_recipe():
    assert trained_families({"dataset": {"proportions": {"cube": 1}}}) == set()
    record = {"dataset": {"proportions": {"cube": 1, "other": 2}, "negatives": ["torus", "bowl"]}}
    assert trained_families(record) == {"torus", "bowl"}
    # An ensemble's members are trained on the four; its gate, on the negatives it names.
    gated = {"dataset": {"proportions": {"cube": 1}}, "gate": record}
    assert trained_families(gated) == {"torus", "bowl"}


@pytest.mark.slow
def test_every_family_is_measured_against_the_four_classes():
    classifier = Classifier("default", rejector=None)
    # The shipped checkpoint is an ensemble: no energy score, and its members' disagreement
    # (model.inference.Classifier)
    assert default_scores(classifier) == ["max_softmax", "mahalanobis", "mutual_information"]
    results = measure(classifier, "default", ["max_softmax", "mutual_information"], 0.1, 24, 6,
                      ["torus", "bowl"], 0, np.zeros((0, 30, 30, 30), np.uint8))
    for row in results.values():
        assert set(row["families"]) == {"torus", "bowl"}
        for figures in row["families"].values():
            assert figures["held_out"] and 0 <= figures["auroc"] <= 1
            assert 0 <= figures["rejected"] <= 1
        assert 0 <= row["false_rejection"] <= 0.5
    assert "| torus | yes |" in table(results)
    assert summary_line(results).startswith("heldout_auroc=")
