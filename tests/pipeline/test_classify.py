import numpy as np
import pytest

from model.inference import Assessment, Classifier
from pipeline.classify import UNKNOWN, PartSpec, classify_object, up_frame
from pipeline.io import Cloud
from pipeline.scene import SegmentedScene, process_segmented
from pipeline.segmentation import SceneSegments
from shapes.dataset import DatasetSpec, render_shape
from shapes.kinds import RECOVERY_KIND


def _plane(n, offset):
    u = np.linspace(0, 0.2, n)
    x, y = np.meshgrid(u, u)
    return np.c_[x.ravel(), y.ravel(), np.zeros(x.size)] + offset


class Fake:
    """Sure of "cube" for clouds of at most `limit` points, unsure otherwise; counts calls. Its
    rejector refuses clouds of more than `accept_limit` points (score: minus the points)."""

    def __init__(self, limit, accept_limit=None):
        self.limit, self.accept_limit, self.calls = limit, accept_limit, 0

    def __call__(self, clouds):
        self.calls += 1
        sizes = np.array([len(c) for c in clouds])
        probabilities = np.array([[0.9, 0.05, 0.03, 0.02] if size <= self.limit else
                                  [0.4, 0.3, 0.2, 0.1] for size in sizes])
        if self.accept_limit is None:
            return Assessment(probabilities, np.ones(len(sizes), bool), np.full(len(sizes), np.nan))
        return Assessment(probabilities, sizes <= self.accept_limit, -sizes.astype(float))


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
    assert not result.rejected and np.isnan(result.score)


PLATES = PartSpec(normal_radius=0.03, neighbours=10, smoothness_deg=10, min_part=20)


def _plates():
    floor = _plane(20, 0)
    return np.concatenate([floor, floor[:, [0, 2, 1]] + np.array([0, 0.2, 0.01])])


def test_an_object_rejected_whole_and_in_parts_is_unknown_however_confident():
    result = classify_object(_plates(), [0, 0, 1], Fake(limit=10_000, accept_limit=10),
                             PLATES, viewpoint=(0.1, -1, 1))
    assert (result.label, result.recovery, result.rejected) == (UNKNOWN, True, True)
    assert result.score == -800 and result.confidence == 0.9
    assert result.parts and all(not part.accepted for part in result.parts)


def test_an_object_rejected_whole_takes_the_class_of_its_accepted_parts():
    result = classify_object(_plates(), [0, 0, 1], Fake(limit=10_000, accept_limit=400),
                             PLATES, viewpoint=(0.1, -1, 1))
    assert (result.label, result.recovery, result.rejected) == ("cube", False, True)
    assert len(result.parts) == 2 and all(part.accepted for part in result.parts)


def test_a_rejected_object_goes_to_recovery_flagged_in_the_result():
    points = _plates()
    viewpoint = np.array([0.1, -1, 1])
    scene = SegmentedScene(Cloud(points, {}, viewpoint, "plates"),
                           SceneSegments(None, np.array([], int), np.array([0.0, 0, 1]), 0.0,
                                         [np.arange(len(points))], viewpoint=viewpoint),
                           len(points), {})
    small = Fake(limit=10_000, accept_limit=10)
    [item] = process_segmented(scene, small)[0]["objects"]
    assert (item["class"], item["recovery"], item["rejected"], item["score"]) == (
        UNKNOWN, True, True, -800.0)
    assert item["primitive"]["kind"] == RECOVERY_KIND
    assert all(part["rejected"] for part in item["parts"])
    [kept] = process_segmented(scene, Fake(limit=10_000))[0]["objects"]
    assert (kept["class"], kept["rejected"]) == ("cube", False) and np.isnan(kept["score"])


class FiveClasses:
    """A model trained with negative shapes: sure of `other` for clouds of more than `limit`
    points, sure of "cube" for the others."""

    def __init__(self, limit):
        self.limit = limit

    def __call__(self, clouds):
        probabilities = np.array([[0.05, 0.02, 0.02, 0.01, 0.9] if len(c) > self.limit else
                                  [0.9, 0.04, 0.03, 0.02, 0.01] for c in clouds])
        return Assessment(probabilities, np.ones(len(clouds), bool), np.full(len(clouds), np.nan))


def test_an_object_called_other_is_refused_and_its_parts_decide():
    unknown = classify_object(_plates(), [0, 0, 1], FiveClasses(limit=10), PLATES,
                              viewpoint=(0.1, -1, 1))
    assert (unknown.label, unknown.recovery, unknown.rejected) == (UNKNOWN, True, True)
    assert all(part.label == "other" for part in unknown.parts)
    merged = classify_object(_plates(), [0, 0, 1], FiveClasses(limit=500), PLATES,
                             viewpoint=(0.1, -1, 1))
    assert (merged.label, merged.recovery, merged.rejected) == ("cube", False, True)


@pytest.fixture(scope="module")
def shipped():
    return Classifier("default")


def test_the_shipped_classifier_knows_generated_shapes(shipped):
    spec = DatasetSpec()
    kinds = ["cube", "cylinder", "cone", "sphere"] * 3
    clouds = [render_shape(k, np.random.default_rng(100 + i), spec).points
              for i, k in enumerate(kinds)]
    assessment = shipped([c.astype(float) for c in clouds])
    predicted = assessment.probabilities.argmax(axis=1)
    assert assessment.accepted.all()  # no rejector is shipped beside the default checkpoint
    assert np.mean([["cube", "cylinder", "cone", "sphere"][p] == k
                    for p, k in zip(predicted, kinds, strict=True)]) >= 0.75
