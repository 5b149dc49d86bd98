import numpy as np
import pytest

from model.inference import Classifier
from pipeline.classify import UNKNOWN, PartSpec, classify_object, up_frame
from shapes.dataset import DatasetSpec, render_shape


def _plane(n, offset):
    u = np.linspace(0, 0.2, n)
    x, y = np.meshgrid(u, u)
    return np.c_[x.ravel(), y.ravel(), np.zeros(x.size)] + offset


class Fake:
    """Sure of "cube" for clouds of at most `limit` points, unsure otherwise; counts calls."""

    def __init__(self, limit):
        self.limit, self.calls = limit, 0

    def __call__(self, clouds):
        self.calls += 1
        return np.array([[0.9, 0.05, 0.03, 0.02] if len(c) <= self.limit else
                         [0.4, 0.3, 0.2, 0.1] for c in clouds])


def test_up_frame_takes_up_to_z():
    up = np.array([0.3, -0.5, 0.8])
    rotation = up_frame(up)
    assert np.allclose(rotation @ (up / np.linalg.norm(up)), [0, 0, 1])
    assert np.allclose(rotation @ rotation.T, np.eye(3))


def test_a_confident_object_is_classified_whole():
    points = _plane(20, 0)
    result = classify_object(points, [0, 0, 1], Fake(limit=10_000))
    assert (result.label, result.iterations, result.recovery) == ("cube", 1, False)
    assert len(result.parts) == 1


def test_an_uncertain_object_is_split_into_parts():
    # Two perpendicular plates: region growing splits them, each part is small enough.
    floor = _plane(20, 0)
    wall = floor[:, [0, 2, 1]] + np.array([0, 0.2, 0.01])
    points = np.concatenate([floor, wall])
    fake = Fake(limit=400)
    result = classify_object(points, [0, 0, 1], fake, PartSpec(normal_radius=0.03, neighbours=10,
                                                               smoothness_deg=10, min_part=20),
                             viewpoint=(0.1, -1, 1))
    assert result.label == "cube" and not result.recovery and result.iterations == 2
    assert len(result.parts) == 2 and sum(len(p.index) for p in result.parts) > 0.95 * 800
    assert fake.calls == 2


def test_what_stays_uncertain_goes_to_recovery():
    points = np.concatenate([_plane(20, 0), _plane(20, 0)[:, [0, 2, 1]] + [0, 0.2, 0.01]])
    result = classify_object(points, [0, 0, 1], Fake(limit=10), PartSpec(
        normal_radius=0.03, neighbours=10, smoothness_deg=10, min_part=20), viewpoint=(0, -1, 1))
    assert result.label == UNKNOWN and result.recovery


@pytest.fixture(scope="module")
def shipped():
    return Classifier("default")


def test_the_shipped_classifier_knows_generated_shapes(shipped):
    spec = DatasetSpec()
    kinds = ["cube", "cylinder", "cone", "sphere"] * 3
    clouds = [render_shape(k, np.random.default_rng(100 + i), spec).points
              for i, k in enumerate(kinds)]
    predicted = shipped([c.astype(float) for c in clouds]).argmax(axis=1)
    assert np.mean([["cube", "cylinder", "cone", "sphere"][p] == k
                    for p, k in zip(predicted, kinds, strict=True)]) >= 0.75
