"""The chain on real Kinect scans beside the project (../shared/real); skipped without them."""

import csv

import numpy as np
import pytest

from pipeline.classify import Classifier, up_frame
from pipeline.io import read_cloud, voxel_downsample
from pipeline.segmentation import segment_scene
from tests.helpers import REPO

REAL = REPO.parent / "shared" / "real"
pytestmark = pytest.mark.skipif(not (REAL / "manifest.csv").is_file(),
                                reason=f"the real scans are not beside the project ({REAL})")
SCENES = [f"mosd/learn/learn{i}.pcd" for i in (0, 3, 6, 9, 12, 33, 36)]


@pytest.fixture(scope="module")
def labelled():
    with open(REAL / "manifest.csv") as manifest:
        rows = list(csv.DictReader(manifest))
    out = []
    for scene in SCENES:
        cloud = voxel_downsample(read_cloud(REAL / scene), 0.004)
        objects = []
        for row in rows:
            if row["cloud"] == scene and row["labels"] != "all":
                low, high = map(int, row["labels"].split("-"))
                label = cloud.fields["label"]
                objects.append((row["class"], np.flatnonzero((label >= low) & (label <= high))))
        out.append((cloud, segment_scene(cloud.points), objects))
    return out


def test_segmentation_finds_the_labelled_objects(labelled):
    found = []
    for _, segments, objects in labelled:
        for _, truth in objects:
            iou = max((len(np.intersect1d(o, truth)) / len(np.union1d(o, truth))
                       for o in segments.objects), default=0)
            found.append(iou >= 0.5)
    assert np.mean(found) >= 0.8


def test_the_shipped_classifier_names_real_objects(labelled):
    classifier = Classifier("default")
    right = []
    for cloud, segments, objects in labelled:
        rotation = up_frame(segments.up)
        for kind, truth in objects:
            if kind != "other":
                probabilities = classifier([cloud.points[truth] @ rotation.T])[0]
                right.append(["cube", "cylinder", "cone", "sphere"][probabilities.argmax()] == kind)
    assert np.mean(right) >= 0.85
