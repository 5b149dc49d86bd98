"""Scoring the classifier and the pipeline against labelled objects.

A manifest (the format of `../shared/real/README.md`: `cloud,labels,class,note`) names labelled
objects: the points of a cloud whose per-point `label` lies in LO..HI, or `all` of its points.
Here: reading manifests, cutting objects out, matching segmented clusters to labelled objects by
IoU, and the metrics published from them (confusion, precision/recall/F1, calibration, temperature
scaling).
"""

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shapes import CLASSES, InputError

OTHER = "other"
LABELS = (*CLASSES, OTHER)


@dataclass(frozen=True)
class LabelledObject:
    """One manifest row: `labels` None means every point of the cloud."""

    cloud: Path
    labels: tuple[int, int] | None
    kind: str
    note: str = ""

    @property
    def labels_text(self) -> str:
        return "all" if self.labels is None else f"{self.labels[0]}-{self.labels[1]}"


def parse_labels(text: str) -> tuple[int, int] | None:
    """`all` -> None; `LO-HI` -> (LO, HI) with 0 <= LO <= HI."""
    text = text.strip()
    if text == "all":
        return None
    low, sep, high = text.partition("-")
    if not sep or not low.isdigit() or not high.isdigit() or int(low) > int(high):
        raise InputError(f"labels must be 'all' or LO-HI with LO <= HI, got {text!r}")
    return int(low), int(high)


def read_manifest(path) -> tuple[list[LabelledObject], list[str]]:
    """The manifest's objects (cloud paths relative to its folder) and one message per bad row."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"manifest {path} does not exist")
    with open(path, newline="") as file:
        reader = csv.DictReader(file)
        missing = {"cloud", "labels", "class"} - set(reader.fieldnames or ())
        if missing:
            raise InputError(f"{path}: no column {', '.join(sorted(missing))} "
                             "(expected cloud,labels,class,note)")
        objects, problems = [], []
        for line, row in enumerate(reader, start=2):
            try:
                if not (row["cloud"] or "").strip():
                    raise InputError("empty cloud")
                kind = (row["class"] or "").strip()
                if kind not in LABELS:
                    raise InputError(f"unknown class {kind!r} (known: {', '.join(LABELS)})")
                objects.append(LabelledObject(path.parent / row["cloud"].strip(),
                                              parse_labels(row["labels"] or ""), kind,
                                              (row.get("note") or "").strip()))
            except InputError as error:
                problems.append(f"{path}:{line}: {error}")
    return objects, problems


def object_points(cloud, labels: tuple[int, int] | None) -> np.ndarray:
    """Indices of the cloud's points that make the object."""
    if labels is None:
        return np.arange(len(cloud))
    if "label" not in cloud.fields:
        raise InputError(f"{cloud.source}: no per-point 'label' field for labels "
                         f"{labels[0]}-{labels[1]}")
    label = cloud.fields["label"]
    index = np.flatnonzero((label >= labels[0]) & (label <= labels[1]))
    if len(index) == 0:
        raise InputError(f"{cloud.source}: no point has a label in {labels[0]}-{labels[1]}")
    return index


def iou_matrix(found: list[np.ndarray], truth: list[np.ndarray]) -> np.ndarray:
    """IoU of every (found, truth) pair of index sets."""
    out = np.zeros((len(found), len(truth)))
    for i, f in enumerate(found):
        for j, t in enumerate(truth):
            common = len(np.intersect1d(f, t, assume_unique=True))
            out[i, j] = common / (len(f) + len(t) - common) if common else 0.0
    return out


@dataclass(frozen=True)
class Matching:
    """found_of[j]: the cluster matched to truth j (-1: missed), one to one; iou[j]: truth j's
    best IoU with any cluster. over: missed truths split among several clusters (each holding
    >= 20 % of it); under: clusters holding >= 20 % of several truths."""

    found_of: np.ndarray
    iou: np.ndarray
    over: int
    under: int

    @property
    def recall(self) -> float:
        return float(np.mean(self.found_of >= 0)) if len(self.found_of) else float("nan")


def match(found: list[np.ndarray], truth: list[np.ndarray], threshold: float = 0.5) -> Matching:
    """Pair clusters with labelled objects, highest IoU first, each at most once."""
    ious = iou_matrix(found, truth)
    found_of = np.full(len(truth), -1)
    taken = np.zeros(len(found), bool)
    for i, j in zip(*np.unravel_index(np.argsort(-ious, axis=None), ious.shape), strict=True):
        if ious[i, j] < threshold:
            break
        if not taken[i] and found_of[j] < 0:
            found_of[j], taken[i] = i, True
    # Share of each truth that each cluster holds.
    share = np.array([[len(np.intersect1d(f, t, assume_unique=True)) / len(t) for t in truth]
                      for f in found]).reshape(len(found), len(truth))
    holds = share >= 0.2
    over = int(sum(1 for j in range(len(truth)) if found_of[j] < 0 and holds[:, j].sum() > 1))
    under = int((holds.sum(axis=1) > 1).sum())
    best = ious.max(axis=0) if len(found) else np.zeros(len(truth))
    return Matching(found_of, best, over, under)


def confusion(true: list[str], predicted: list[str], labels=CLASSES) -> np.ndarray:
    """Counts: rows true, columns predicted, over `labels` (other labels ignored)."""
    index = {name: i for i, name in enumerate(labels)}
    out = np.zeros((len(labels), len(labels)), int)
    for t, p in zip(true, predicted, strict=True):
        if t in index and p in index:
            out[index[t], index[p]] += 1
    return out


def per_class(matrix: np.ndarray, labels=CLASSES) -> dict:
    """Precision, recall, F1 and support per class from a confusion matrix."""
    out = {}
    for i, name in enumerate(labels):
        tp, predicted, support = matrix[i, i], matrix[:, i].sum(), matrix[i].sum()
        precision = tp / predicted if predicted else float("nan")
        recall = tp / support if support else float("nan")
        f1 = (2 * precision * recall / (precision + recall)
              if predicted and support and precision + recall > 0 else float("nan"))
        out[name] = {"precision": float(precision), "recall": float(recall), "f1": float(f1),
                     "n": int(support)}
    return out


def calibration(probabilities: np.ndarray, labels: np.ndarray, bins: int = 10) -> dict:
    """Expected calibration error over equal-width confidence bins, and the bins (for a
    reliability diagram): lower edge, count, mean confidence, accuracy."""
    probabilities, labels = np.asarray(probabilities), np.asarray(labels)
    confidence = probabilities.max(axis=1)
    right = probabilities.argmax(axis=1) == labels
    which = np.minimum((confidence * bins).astype(int), bins - 1)
    table, ece = [], 0.0
    for b in range(bins):
        mine = which == b
        if mine.any():
            gap = abs(confidence[mine].mean() - right[mine].mean())
            ece += mine.mean() * gap
            table.append({"low": b / bins, "n": int(mine.sum()),
                          "confidence": float(confidence[mine].mean()),
                          "accuracy": float(right[mine].mean())})
    return {"ece": float(ece), "bins": table}


def fit_temperature(logits: np.ndarray, labels: np.ndarray) -> float:
    """The temperature T minimising the negative log-likelihood of softmax(logits / T)."""
    from scipy.optimize import minimize_scalar
    from scipy.special import log_softmax

    logits, labels = np.asarray(logits, float), np.asarray(labels)

    def nll(log_t):
        return -log_softmax(logits / np.exp(log_t), axis=1)[np.arange(len(labels)), labels].mean()

    return float(np.exp(minimize_scalar(nll, bounds=(-3, 3), method="bounded").x))


def camera_up(pitch_deg: float) -> np.ndarray:
    """"Up" in a depth camera's optical frame (x right, y down, z forward) when the camera looks
    down by `pitch_deg`: the rule for clouds without a support plane."""
    pitch = np.radians(pitch_deg)
    return np.array([0.0, -np.cos(pitch), -np.sin(pitch)])


class SceneCache:
    """Clouds read once, downsampled as the pipeline does, with their support plane's "up"."""

    def __init__(self, spec, camera_pitch_deg: float = 45.0):
        self.spec, self.camera_up = spec, camera_up(camera_pitch_deg)
        self._clouds, self._ups = {}, {}

    def cloud(self, path):
        from pipeline.io import read_cloud, voxel_downsample

        if path not in self._clouds:
            self._clouds[path] = voxel_downsample(read_cloud(path), self.spec.voxel_size)
        return self._clouds[path]

    def up(self, path, labels: tuple[int, int] | None) -> tuple[np.ndarray, str]:
        """The support plane's normal and "plane", or the camera's up and "camera" when the
        cloud has no support plane or the object is the whole cloud (labels None: a single
        object cut out of its scene)."""
        from pipeline.segmentation import segment_scene

        if labels is None:
            return self.camera_up, "camera"
        if path not in self._ups:
            cloud = self.cloud(path)
            try:
                self._ups[path] = (segment_scene(cloud.points, self.spec.scene,
                                                 cloud.viewpoint).up, "plane")
            except InputError:
                self._ups[path] = (self.camera_up, "camera")
        return self._ups[path]


def classify_objects(objects: list[LabelledObject], classifier, cache: SceneCache,
                     progress=None) -> tuple[list[dict], list[str]]:
    """Oracle segmentation: each object's points cut out by its labels, in its scene's "up"
    frame, through the pipeline's confidence loop. One row per object, one message per object
    that could not be read."""
    from pipeline.classify import classify_object

    rows, problems = [], []
    for item in progress(objects) if progress else objects:
        try:
            cloud = cache.cloud(item.cloud)
            index = object_points(cloud, item.labels)
            if len(index) < 2:
                raise InputError(f"{item.cloud}: {len(index)} point in labels {item.labels_text}")
            up, up_from = cache.up(item.cloud, item.labels)
            decision = classify_object(cloud.points[index], up, classifier, cache.spec.parts,
                                       cloud.viewpoint)
        except InputError as error:
            problems.append(f"{item.cloud.name} {item.labels_text}: {error}")
            continue
        rows.append({"cloud": str(item.cloud), "labels": item.labels_text, "true": item.kind,
                     "pred": decision.label, "confidence": decision.confidence,
                     **dict(zip(CLASSES, map(float, decision.probabilities), strict=True)),
                     "iterations": decision.iterations, "recovery": decision.recovery,
                     "n_points": len(index), "up": up_from, "note": item.note})
    return rows, problems


@dataclass
class LabelledScene:
    """A cloud with its labelled objects: (class, indices into the cloud) each."""

    name: str
    cloud: object
    objects: list[tuple[str, np.ndarray]]


def labelled_scenes(objects: list[LabelledObject], cache: SceneCache) -> tuple[
        list[LabelledScene], list[str]]:
    """The manifest's scene clouds (those with LO-HI labels), each with its objects."""
    by_cloud: dict[Path, list[LabelledObject]] = {}
    for item in objects:
        if item.labels is not None:
            by_cloud.setdefault(item.cloud, []).append(item)
    scenes, problems = [], []
    for path, items in by_cloud.items():
        try:
            cloud = cache.cloud(path)
        except InputError as error:
            problems.append(f"{path.name}: {error}")
            continue
        truths = []
        for item in items:
            try:
                truths.append((item.kind, object_points(cloud, item.labels)))
            except InputError as error:
                problems.append(f"{path.name} {item.labels_text}: {error}")
        scenes.append(LabelledScene(path.name, cloud, truths))
    return scenes, problems


def evaluate_scenes(scenes: list[LabelledScene], classifier, spec,
                    progress=None) -> tuple[list[dict], list[dict], list[str]]:
    """Each scene end to end through the pipeline, its objects matched to the labelled ones.

    Rows per labelled object (found, IoU, predicted class) and per scene (clusters, matched,
    over- and under-segmented), and one message per scene the pipeline rejected.
    """
    from pipeline.scene import process_scene

    object_rows, scene_rows, problems = [], [], []
    for scene in progress(scenes) if progress else scenes:
        try:
            result, arrays = process_scene(scene.cloud, classifier, spec, downsample=False)
        except InputError as error:
            problems.append(f"{scene.name}: {error}")
            continue
        found = [np.flatnonzero(arrays["object_of"] == o["id"]) for o in result["objects"]]
        matching = match(found, [index for _, index in scene.objects])
        for (kind, index), cluster, iou in zip(scene.objects, matching.found_of, matching.iou,
                                               strict=True):
            item = result["objects"][cluster] if cluster >= 0 else None
            object_rows.append({"scene": scene.name, "true": kind, "n_points": len(index),
                                "found": bool(cluster >= 0), "iou": float(iou),
                                "pred": item["class"] if item else "",
                                "confidence": item["confidence"] if item else float("nan")})
        scene_rows.append({"scene": scene.name, "objects": len(scene.objects),
                           "clusters": len(found), "matched": int((matching.found_of >= 0).sum()),
                           "over": matching.over, "under": matching.under,
                           "seconds": sum(result["timings_s"].values())})
    return object_rows, scene_rows, problems


def recipe_split(record: dict, split: str, size: int):
    """`size` shapes of a split of the dataset recipe a checkpoint was trained on (the training
    split never: the splits are disjoint random streams)."""
    from shapes.dataset import DatasetSpec, generate

    if split == "train":
        raise InputError("evaluating on the training split would not measure anything")
    spec = DatasetSpec.from_config(record["dataset"] | {"splits": {split: size}})
    return generate(spec)[split]


def synthetic_scenes(count: int, seed: int, voxel_size: float) -> list[LabelledScene]:
    """Generated scenes (shapes.scenes) with their objects as labelled ones."""
    from pipeline.io import Cloud, voxel_downsample
    from shapes.scenes import make_scene

    scenes = []
    for number in range(count):
        scene = make_scene(np.random.default_rng([seed, number]))
        cloud = voxel_downsample(Cloud(scene.points, {"object_id": scene.object_id},
                                       scene.cameras.mean(axis=0), f"scene{number}"), voxel_size)
        ids = cloud.fields["object_id"]
        scenes.append(LabelledScene(f"scene{number}", cloud, [
            (p.kind, np.flatnonzero(ids == k)) for k, p in enumerate(scene.primitives, start=1)]))
    return scenes


def summary(true: list[str], predicted: list[str], probabilities: np.ndarray) -> dict:
    """accuracy, n, per-class figures, confusion and calibration of four-class predictions
    (`unknown` counts as wrong)."""
    labels = np.array([CLASSES.index(t) for t in true])
    matrix = confusion(true, predicted)
    right = np.array(true) == np.array(predicted)
    return {"accuracy": float(right.mean()) if len(right) else float("nan"), "n": len(true),
            "per_class": per_class(matrix), "confusion": matrix.tolist(),
            "calibration": calibration(probabilities, labels) if len(true) else None}
