"""model.metrics: calibration error and temperature scaling on cases with known answers."""

import numpy as np
import pytest

from model.metrics import calibration, fit_temperature


def test_calibration_error_of_known_bins():
    # Two bins: confidence 0.95 right half the time, 0.65 always right.
    probabilities = np.array([[0.95, 0.05]] * 4 + [[0.35, 0.65]] * 4)
    labels = np.array([0, 0, 1, 1, 1, 1, 1, 1])
    result = calibration(probabilities, labels)
    assert result["ece"] == pytest.approx(0.5 * 0.45 + 0.5 * 0.35)
    assert [(b["low"], b["n"], b["accuracy"]) for b in result["bins"]] == [(0.6, 4, 1.0),
                                                                           (0.9, 4, 0.5)]


def test_temperature_softens_overconfident_logits():
    rng = np.random.default_rng(0)
    logits = rng.normal(0, 2, (4000, 4))
    chances = np.exp(logits) / np.exp(logits).sum(axis=1, keepdims=True)
    labels = np.array([rng.choice(4, p=p) for p in chances])  # calibrated at T = 1
    assert fit_temperature(logits, labels) == pytest.approx(1, rel=0.1)
    assert fit_temperature(3 * logits, labels) == pytest.approx(3, rel=0.1)
