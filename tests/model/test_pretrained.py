"""The shipped checkpoint (`checkpoint=default`) still scores what it recorded."""

import json

import numpy as np
import pytest

from model import checkpoint as ckpt
from model.inference import predict
from model.metrics import score
from shapes import CLASSES
from shapes.dataset import DatasetSpec, generate

DEFAULT = ckpt.PRETRAINED / "default"


@pytest.fixture(scope="module")
def shipped():
    if not (DEFAULT / "metrics.json").is_file():
        pytest.fail(f"{DEFAULT} is missing: make it with `python train.py experiment=pretrained`")
    model, record = ckpt.load_classifier("default")
    return model, record, json.loads((DEFAULT / "metrics.json").read_text())


def test_the_default_checkpoint_scores_its_recorded_test_accuracy(shipped):
    model, record, metrics = shipped
    # The test split it was scored on, regenerated from the recipe recorded with it.
    test_size = record["dataset"]["splits"]["test"]
    spec = DatasetSpec.from_config(record["dataset"] | {"splits": {"test": test_size}})
    split = generate(spec, workers=1)["test"]
    result = score(predict(model, split.voxels, 100), split.labels)
    assert result["accuracy"] == pytest.approx(metrics["test_accuracy"], abs=1.5 / test_size)
    assert np.abs(np.array(result["confusion"]) - np.array(metrics["confusion"])).sum() <= 2
    assert metrics["test_accuracy"] >= 0.9
    assert record["classes"] == list(CLASSES) and record["model"]["name"] == "thesis"


def test_the_default_checkpoint_gives_the_logits_it_was_shipped_with(shipped):
    model, _, _ = shipped
    centred = np.indices((30, 30, 30)) - 14.5
    ball = ((centred**2).sum(axis=0) < 100).astype(np.uint8)
    box = np.zeros((30, 30, 30), np.uint8)
    box[5:25, 8:22, 3:12] = 1
    box[6:24, 9:21, 4:11] = 0  # a hollow box
    speckle = (np.random.default_rng(0).random((30, 30, 30)) < 0.05).astype(np.uint8)
    # The logits of these grids when the checkpoint was shipped (robust recipe, December 2026): a
    # change of the net's code or of the checkpoint's loading shows here first.
    before = [[-86.48934, 8.578864, 12.598703, 63.64155],
              [12.929439, 6.193901, -6.487904, -13.663105],
              [-2.5286121, 0.6367577, -1.5397305, 1.0418215]]
    voxels = np.stack([ball, box, speckle])
    assert np.allclose(model(voxels), before, rtol=1e-5, atol=1e-5)
    assert np.array_equal(model(voxels), model.logits(model.features(voxels)))
