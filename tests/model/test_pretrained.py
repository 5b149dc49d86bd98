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
