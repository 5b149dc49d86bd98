"""Classifying the objects of a scene: parts, the shared voxelizer, the confidence loop.

An object is first classified whole. Below the confidence threshold (the thesis: 0.7) it is split
into parts by region growing and each part is classified; a part still below the threshold is split
again with the curvature threshold and the neighbour count reduced by 20 %, up to the iteration
limit (3). What stays uncertain goes to recovery: class `unknown`, gripped by its bounding box. A
classifier with an open-set rejector (model.openset) may refuse a cloud as none of the four classes,
and a model trained with negative shapes may call it `other`: such an object or part is refused and
counts as uncertain, whatever its confidence, so an object refused whole is split into parts (it
may be several objects merged), and with no part accepted it is `unknown`. Points are rotated into
the frame of the support plane ("up" = z) before they are voxelized, as the training grids are.

`load_classifier` makes the classifier a config names: a trained network
(`model.inference.Classifier`) or, for `checkpoint=geometric`, the geometric baseline
(`pipeline.geometric`).
"""

from dataclasses import dataclass, field, replace

import numpy as np

from model.inference import BESIDE, Classifier
from pipeline import checks
from pipeline.geometric import GEOMETRIC, GeometricClassifier
from pipeline.segmentation import estimate_normals, region_growing
from shapes import CLASSES
from shapes.kinds import OPEN_SET_CLASSES, OTHER

UNKNOWN = "unknown"


def load_classifier(checkpoint="default", rejector=BESIDE,
                    symmetric: bool = True) -> Classifier | GeometricClassifier:
    """The geometric baseline for `checkpoint=geometric`, else the trained network of the
    checkpoint (`default`, a run folder or a checkpoint path) with its `rejector`, `symmetric` or
    not, softened by the temperature stored with it (model.inference.Classifier)."""
    if str(checkpoint) == GEOMETRIC:
        return GeometricClassifier(rejector)
    return Classifier(checkpoint, rejector=rejector, symmetric=symmetric)


@dataclass(frozen=True)
class PartSpec:
    """Region growing (PCL names) and the confidence loop."""

    normal_radius: float = 0.01
    neighbours: int = 30
    smoothness_deg: float = 8.0
    curvature: float = 0.05
    min_part: int = 50
    confidence: float = 0.7
    iterations: int = 3
    reduction: float = 0.2

    def __post_init__(self):
        checks.positive("normal_radius", self.normal_radius)
        checks.positive("curvature", self.curvature)
        checks.angle("smoothness_deg", self.smoothness_deg)
        for name in ("neighbours", "min_part", "iterations"):
            checks.count(name, getattr(self, name))
        checks.fraction("confidence", self.confidence)
        checks.fraction("reduction", self.reduction)


@dataclass
class Part:
    index: np.ndarray  # into the object's points
    probabilities: np.ndarray
    iteration: int
    accepted: bool = True  # by the classifier's open-set rejector
    score: float = float("nan")  # the rejector's score (NaN: no rejector)

    @property
    def label(self) -> str:
        """The top class: one of the four, or `other` from a model trained with negatives."""
        return OPEN_SET_CLASSES[int(np.argmax(self.probabilities))]

    @property
    def confidence(self) -> float:
        return float(np.max(self.probabilities))

    @property
    def refused(self) -> bool:
        """None of the four: refused by the rejector, or classified `other`."""
        return not self.accepted or self.label == OTHER

    def sure(self, threshold: float) -> bool:
        """One of the four, at least `threshold` confident."""
        return not self.refused and self.confidence >= threshold


@dataclass
class ObjectClass:
    """The class of a whole object (or `unknown`), and the parts it was decided from. `rejected`:
    the rejector refused the object whole (its `score`); parts may still have been accepted."""

    label: str
    confidence: float
    probabilities: np.ndarray
    iterations: int
    recovery: bool
    parts: list[Part] = field(default_factory=list)
    rejected: bool = False
    score: float = float("nan")


def up_frame(up: np.ndarray) -> np.ndarray:
    """A rotation (rows: the new axes) taking `up` to +z."""
    z = np.asarray(up, float) / np.linalg.norm(up)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])


def assess_parts(classifier, local: np.ndarray, indices: list[np.ndarray],
                 iteration: int) -> list[Part]:
    """Each index set of the object's points (in the "up" frame) classified as one part."""
    assessment = classifier([local[index] for index in indices])
    return [Part(index, probabilities, iteration, bool(accepted), float(score))
            for index, probabilities, accepted, score in zip(indices, *assessment, strict=True)]


def classify_object(points: np.ndarray, up: np.ndarray, classifier, spec: PartSpec = PartSpec(),
                    viewpoint=(0.0, 0.0, 0.0)) -> ObjectClass:
    """Decide an object's class by the confidence loop (see the module's docstring).

    `classifier(clouds)` gives a model.inference.Assessment: per cloud its probabilities, whether
    the rejector accepts it, and its score."""
    local = points @ up_frame(up).T
    [whole] = assess_parts(classifier, local, [np.arange(len(points))], 1)
    rejection = {"rejected": whole.refused, "score": whole.score}
    if whole.sure(spec.confidence) or len(points) < 2 * spec.min_part:
        sure = whole.sure(spec.confidence)
        return ObjectClass(whole.label if sure else UNKNOWN, whole.confidence, whole.probabilities,
                           1, not sure, [whole], **rejection)
    normals = estimate_normals(points, spec.normal_radius, viewpoint,
                               max_neighbours=spec.neighbours)
    confident, pending, current = [], [np.arange(len(points))], spec
    uncertain: list[Part] = []
    for iteration in range(2, spec.iterations + 1):
        split = [index[region] for index in pending
                 for region in region_growing(points[index], normals.subset(index),
                                              current.neighbours, current.smoothness_deg,
                                              current.curvature, current.min_part)]
        if not split:
            break
        uncertain = []
        for part in assess_parts(classifier, local, split, iteration):
            (confident if part.sure(spec.confidence) else uncertain).append(part)
        pending = [part.index for part in uncertain]
        if not pending:
            break
        current = replace(current, curvature=current.curvature * (1 - spec.reduction),
                          neighbours=max(3, round(current.neighbours * (1 - spec.reduction))))
    if not confident:
        return ObjectClass(UNKNOWN, whole.confidence, whole.probabilities, spec.iterations, True,
                           uncertain, **rejection)
    # The object takes the class that covers most of its confidently classified points.
    sizes = np.array([len(part.index) for part in confident])
    votes = np.bincount([int(np.argmax(p.probabilities)) for p in confident], weights=sizes,
                        minlength=len(CLASSES))
    label = CLASSES[int(np.argmax(votes))]
    mine = np.array([part.label == label for part in confident])
    confidence = float(np.average([p.confidence for p in confident], weights=sizes * mine))
    probabilities = np.average([p.probabilities for p in confident], axis=0, weights=sizes)
    return ObjectClass(label, confidence, probabilities, max(p.iteration for p in confident),
                       False, confident + uncertain, **rejection)
