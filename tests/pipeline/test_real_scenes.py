"""The chain on real Kinect scans beside the project (../shared/real); skipped without them."""

import numpy as np
import pytest

from evaluation.labels import object_points, read_manifest
from evaluation.metrics import match
from model.inference import Classifier
from pipeline.classify import up_frame
from pipeline.io import read_cloud, voxel_downsample
from pipeline.segmentation import segment_scene
from shapes import CLASSES
from tests.helpers import REPO

REAL = REPO.parent / "shared" / "real"
pytestmark = [pytest.mark.slow, pytest.mark.skipif(not (REAL / "manifest.csv").is_file(),
                                                    reason=f"the real scans are not beside the "
                                                           f"project ({REAL})")]
# Boxes, stacked boxes (a box on a box), occluded objects, cans side by side.
SCENES = [f"learn{i}.pcd" for i in (0, 6, 12, 18, 22, 26, 33, 36, 39)]


@pytest.fixture(scope="module")
def labelled():
    manifest = read_manifest(REAL / "manifest.csv")
    objects, problems = manifest.objects, manifest.problems
    assert problems == []
    out = []
    for scene in SCENES:
        cloud = voxel_downsample(read_cloud(REAL / "mosd" / "learn" / scene), 0.004)
        truths = [(o.kind, object_points(cloud, o.labels)) for o in objects
                  if o.cloud.name == scene]
        out.append((cloud, segment_scene(cloud.points, viewpoint=cloud.viewpoint), truths))
    return out


def test_segmentation_finds_the_labelled_objects_even_when_they_touch(labelled):
    found = [match(segments.objects, [t for _, t in truths]).found_of >= 0
             for _, segments, truths in labelled]
    assert np.mean(np.concatenate(found)) >= 0.85


def test_the_shipped_classifier_names_real_objects(labelled):
    classifier = Classifier("default")
    right = []
    for cloud, segments, truths in labelled:
        rotation = up_frame(segments.up)
        for kind, truth in truths:
            if kind != "other":
                probabilities = classifier([cloud.points[truth] @ rotation.T]).probabilities[0]
                right.append(CLASSES[probabilities.argmax()] == kind)
    assert np.mean(right) >= 0.85
