"""The chain against generated scenes with ground truth (shapes.scenes)."""

from dataclasses import replace

import numpy as np
import pytest

from model.inference import Classifier
from pipeline.classify import classify_object
from pipeline.grasping import Gripper, best_grasp
from pipeline.io import Cloud, voxel_downsample
from pipeline.segmentation import segment_scene
from shapes.fitting import fit_primitive
from shapes.scenes import APART, make_scene
from tests.helpers import pipeline_spec


@pytest.fixture(scope="module")
def segmented():
    out = []
    for seed in range(3, 6):
        scene = make_scene(np.random.default_rng(seed), APART)
        cloud = voxel_downsample(Cloud(scene.points, {"object_id": scene.object_id}), 0.004)
        viewpoint = scene.cameras.mean(axis=0)
        out.append((scene, cloud, segment_scene(cloud.points, viewpoint=viewpoint), viewpoint))
    return out


def _match(cloud, segments, number):
    truth = np.flatnonzero(cloud.fields["object_id"] == number)
    best = max(segments.objects, key=lambda o: len(np.intersect1d(o, truth)))
    return best, len(np.intersect1d(best, truth)) / len(np.union1d(best, truth))


def test_segmentation_finds_every_object_and_the_floor(segmented):
    ious = []
    for scene, cloud, segments, _ in segmented:
        assert abs(segments.up[2]) > 0.99
        for number in range(1, len(scene.primitives) + 1):
            ious.append(_match(cloud, segments, number)[1])
    assert min(ious) >= 0.5 and np.median(ious) > 0.85


def test_objects_are_classified_fitted_and_gripped(segmented):
    classifier = Classifier("default")
    right, centre_errors = [], []
    for scene, cloud, segments, viewpoint in segmented:
        for number, truth in enumerate(scene.primitives, start=1):
            index, _ = _match(cloud, segments, number)
            points = cloud.points[index]
            decision = classify_object(points, segments.up, classifier, viewpoint=viewpoint)
            right.append(decision.label == truth.kind)
            fit = fit_primitive(truth.kind, points)
            centre_errors.append(np.linalg.norm(fit.primitive.translation - truth.translation)
                                 / truth.dims.max())
            grasp = best_grasp(fit.primitive, segments.up, points.mean(axis=0), Gripper())
            if grasp is not None:
                # Both contacts lie on the true surface, the jaws do not press along "up".
                assert truth.surface_distance(grasp.points).max() < 0.25 * truth.dims.max()
                line = grasp.points[1] - grasp.points[0]
                assert abs(line @ segments.up) < 0.9 * np.linalg.norm(line)
    assert np.mean(right) >= 0.66
    assert np.median(centre_errors) < 0.15


def test_the_laser_preset_segments_a_scene_at_the_thesis_scale():
    # The same kind of scene 2.5 times larger (objects 15-50 cm on a sand-like floor).
    scene = make_scene(np.random.default_rng(8), replace(APART, bumps=0.004))
    laser = pipeline_spec("lengths=laser")
    assert laser.voxel_size == 0.01 and laser.scene.aligned_deg == 20.0
    cloud = voxel_downsample(Cloud(scene.points * 2.5, {"object_id": scene.object_id}),
                             laser.voxel_size)
    segments = segment_scene(cloud.points, laser.scene, scene.cameras.mean(axis=0) * 2.5)
    ious = [_match(cloud, segments, number)[1] for number in (1, 2, 3)]
    assert min(ious) >= 0.8, ious

