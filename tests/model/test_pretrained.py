"""The shipped checkpoint (`checkpoint=default`, an ensemble: model.ensemble) still scores what it
recorded."""

import json

import numpy as np
import pytest

from model import checkpoint as ckpt
from model.inference import Classifier
from model.metrics import score
from shapes import CLASSES
from shapes.dataset import DatasetSpec, generate

DEFAULT = ckpt.PRETRAINED / "default"


@pytest.fixture(scope="module")
def shipped():
    if not (DEFAULT / "metrics.json").is_file():
        pytest.fail(f"{DEFAULT} is missing: make it with `python train.py experiment=pretrained`")
    read_once = Classifier("default", rejector=None, symmetric=False)
    return read_once, json.loads((DEFAULT / "metrics.json").read_text())


def test_the_default_checkpoint_scores_its_recorded_test_accuracy(shipped):
    classifier, metrics = shipped
    record = classifier.record
    # The test split it was scored on, regenerated from the recipe recorded with it.
    test_size = metrics["test_size"]
    spec = DatasetSpec.from_config(record["dataset"] | {"splits": {"test": test_size}})
    split = generate(spec, workers=1)["test"]
    result = score(classifier.grids(split.voxels), split.labels)
    assert result["accuracy"] == pytest.approx(metrics["test_accuracy"], abs=1.5 / test_size)
    assert np.abs(np.array(result["confusion"]) - np.array(metrics["confusion"])).sum() <= 2
    assert metrics["test_accuracy"] >= 0.98 and metrics["test_accuracy_symmetric"] >= 0.99
    assert record["classes"] == list(CLASSES) and record["model"]["name"] == "thesis"
    assert record["members"] == len(metrics["members"]) == len(classifier.models)


def test_the_default_checkpoint_gives_the_logits_it_was_shipped_with(shipped):
    classifier, _ = shipped
    centred = np.indices((30, 30, 30)) - 14.5
    ball = ((centred**2).sum(axis=0) < 100).astype(np.uint8)
    box = np.zeros((30, 30, 30), np.uint8)
    box[5:25, 8:22, 3:12] = 1
    box[6:24, 9:21, 4:11] = 0  # a hollow box
    speckle = (np.random.default_rng(0).random((30, 30, 30)) < 0.05).astype(np.uint8)
    # The ensemble's logits (the logarithm of its mean probabilities, 1e-30 at least) of these
    # grids when it was shipped (December 2026): a change of the net's code, of the checkpoint's
    # loading or of the ensemble's reading shows here first.
    before = [[-69.07755, -1.3862947, -20.486059, -0.28768194],
              [-0.67882687, -0.7107051, -11.108253, -6.5186415],
              [-0.8221054, -1.3850487, -1.7888434, -1.9447031]]
    # Its gate's logits (the four classes and `other`): the solid ball, which no view of a
    # sphere is, it takes for `other`.
    gate = [[-62.488525, -3.7964902, -6.7207389, 27.195261, 28.526398],
            [5.778266, 4.1896129, -14.647546, -3.4159775, 0.59111816],
            [0.1726349, 1.4842005, -0.54486167, -1.3520994, -1.287998]]
    voxels = np.stack([ball, box, speckle])
    activations = classifier.activations(voxels)
    assert np.allclose(activations.logits, before, rtol=1e-5, atol=1e-5)
    assert np.allclose(activations.gate, gate, rtol=1e-5, atol=1e-4)
    for model in [*classifier.models, classifier.gate]:
        assert np.array_equal(model(voxels), model.logits(model.features(voxels)))


def test_the_default_checkpoint_rejects_by_its_gate(shipped):
    _, metrics = shipped
    beside = Classifier("default")  # rejector.json and calibration.json beside it
    assert beside.rejector.score == "not_other" and beside.rejector.symmetric
    assert beside.rejector.threshold == metrics["rejector"]["threshold"]
    assert beside.record["gate"]["classes"] == [*CLASSES, "other"]
