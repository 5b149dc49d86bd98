"""Inference: class probabilities from a model, and a trained classifier ready for point clouds.

Training scores its validation and test splits with `predict`; the scene pipeline and the
evaluation use `Classifier`, which loads a checkpoint with the voxelizer settings it was trained
with and, where one is given or saved beside the checkpoint, its open-set rejector
(model.openset). A model that reads point sets (the checkpoint record's `input`) gets them made
from the clouds with the same settings, and from an occupancy grid out of its occupied voxels'
centres. A `symmetric` classifier (the default) averages the net's logits and features over the
eight symmetries training draws from (model.symmetry): on the checkpoint shipped before
December 2026 that took the real objects of ../shared/real from 0.939 to 0.956 and their
calibration error from 0.061 to 0.044, for eight times the inference. A checkpoint that is an
ensemble (model.ensemble) is read as one classifier: its members' probabilities averaged, their
features side by side; its gate (model.checkpoint.gate_folder), where it has one, is read beside
them for the open-set score `not_other` only (alone or combined). Its probabilities are softened
by a temperature: the one stored beside the checkpoint where there is one
(model.checkpoint.CALIBRATION_FILE, as model.ensemble stores for an ensemble), 1 otherwise;
`calibrate` fits it on the recipe's validation split. Nothing here depends on training code.
"""

from pathlib import Path
from typing import NamedTuple

import jax
import numpy as np
from flax import nnx
from scipy.special import softmax

from model import symmetry
from model.metrics import calibration, fit_temperature, log_probabilities
from model.openset import (
    FIT,
    OTHER_INDEX,
    REJECTOR_FILE,
    Rejector,
    predicted_class,
    reads_gate,
    score_parts,
)
from shapes import CLASSES, InputError
from shapes.dataset import DATA_PACKAGES
from shapes.dataset import versions as package_versions
from shapes.fitting import grid_residual
from shapes.kinds import OPEN_SET_CLASSES
from shapes.pointsets import grid_point_set, point_set
from shapes.voxelize import VoxelSpec, voxelize

MODEL_PACKAGES = ("jax", "jaxlib", "flax", "optax", "orbax-checkpoint", *DATA_PACKAGES)
BESIDE = "beside"  # the rejector or temperature saved in the checkpoint's folder, if there is one
GRIDS = {"kind": "grids"}  # the input of checkpoints whose record does not name one
SAMPLING_SEED = 0  # the point set of a cloud is drawn alike on every call


def versions() -> dict:
    """Versions of Python and of the packages a model's results depend on."""
    return package_versions(MODEL_PACKAGES)


@nnx.jit
def predict_step(model, voxels):
    return jax.nn.softmax(model(voxels))


@nnx.jit
def activations_step(model, voxels):
    """Class probabilities, logits and penultimate features."""
    features = model.features(voxels)
    logits = model.logits(features)
    return jax.nn.softmax(logits), logits, features


def batched(step, model, voxels: np.ndarray, batch_size: int, sharding=None):
    """`step(model, batch)` (an array or a tuple of arrays) over `voxels` in batches, the last one
    padded to a full batch."""
    model.eval()
    out = []
    for start in range(0, len(voxels), batch_size):
        batch = voxels[start:start + batch_size]
        padded = np.concatenate([batch, np.zeros((batch_size - len(batch), *batch.shape[1:]),
                                                 batch.dtype)])
        device_batch = jax.device_put(padded, sharding) if sharding else padded
        out.append(jax.tree.map(np.asarray, step(model, device_batch)))
    # Only the last batch is padded: its padding is what lies past len(voxels).
    return jax.tree.map(lambda *parts: np.concatenate(parts)[:len(voxels)], *out)


def predict(model, voxels: np.ndarray, batch_size: int, sharding=None) -> np.ndarray:
    """Class probabilities (N x classes) in batches, the last one padded to a full batch."""
    return batched(predict_step, model, voxels, batch_size, sharding)


class Activations(NamedTuple):
    """Per grid: logits (N x classes; an ensemble's: the logarithm of its mean probabilities),
    penultimate features (N x features; an ensemble's: its members' side by side), each
    member's own logits (members x N x classes; one net's: its logits), its gate's logits
    (N x classes and `other`; None without a gate) and the fit residual of its predicted class
    (N; shapes.fitting.grid_residual; None unless asked for)."""

    logits: np.ndarray
    features: np.ndarray
    members: np.ndarray
    gate: np.ndarray | None = None
    residuals: np.ndarray | None = None


class Assessment(NamedTuple):
    """Per grid: class probabilities (N x classes), whether the rejector accepts it as one of the
    classes (all True without a rejector) and its open-set score (NaN without one)."""

    probabilities: np.ndarray
    accepted: np.ndarray
    scores: np.ndarray


class Classifier:
    """A trained model, or an ensemble of them, with the voxelizer settings it was trained with and
    an optional rejector.

    `rejector`: a model.openset.Rejector, a path to a rejector.json, None (accept everything) or
    "beside": the rejector.json in the checkpoint's folder where there is one. `temperature`: a
    number, or "beside": the checkpoint's stored one (1 where none is). `symmetric`: the
    net's logits and features averaged over the eight symmetries of model.symmetry (a rejector
    must have been fitted the same way).
    """

    def __init__(self, checkpoint="default", batch_size: int = 32,
                 temperature: float | str = BESIDE,
                 rejector: Rejector | str | Path | None = BESIDE, symmetric: bool = True):
        from model.checkpoint import (
            gate_folder,
            load_classifier,
            load_members,
            positive_temperature,
            resolve,
            stored_temperature,
        )

        self.models, records = zip(*load_members(checkpoint), strict=True)
        self.record = agreed_record(records)
        gate = gate_folder(checkpoint)
        self.gate = None
        if gate is not None:
            self.gate, gate_record = load_classifier(gate)
            check_gate(self.record, gate_record)
            self.record = self.record | {"gate": gate_record}
        self.voxel = VoxelSpec(**self.record["dataset"]["voxel"])
        self.points = self.record.get("input", GRIDS).get("points")
        self.batch_size = batch_size
        self.temperature = (stored_temperature(checkpoint) if temperature == BESIDE
                            else positive_temperature(temperature))
        if not isinstance(symmetric, bool):
            raise InputError(f"symmetric must be true or false, got {symmetric!r}")
        self.symmetric = symmetric
        if rejector == BESIDE:
            beside = resolve(checkpoint) / REJECTOR_FILE
            rejector = beside if beside.is_file() else None
        self.rejector = rejector if rejector is None or isinstance(rejector, Rejector) else (
            Rejector.load(rejector))
        self._check_rejector()

    def __call__(self, clouds: list[np.ndarray]) -> Assessment:
        """Probabilities and acceptance of point clouds already in the "up" frame."""
        if self.points is None:
            return self._assess(np.stack([voxelize(points, self.voxel) for points in clouds]))
        return self._assess(np.stack([
            point_set(points, self.points, self.voxel, np.random.default_rng(SAMPLING_SEED))
            for points in clouds]))

    def grids(self, voxels: np.ndarray) -> np.ndarray:
        """Class probabilities of occupancy grids, softened by the temperature (softmax of the
        logits / T: 1 leaves them as trained, > 1 makes them less confident)."""
        return soften(self._activations(self._inputs(voxels), gate=False)[0], self.temperature)

    def activations(self, voxels: np.ndarray, residuals: bool = False) -> Activations:
        """Logits, penultimate features, the members' logits and the gate's of occupancy grids,
        and where `residuals` asks (the fit scores of model.openset), each grid's fit residual."""
        logits, *rest = self._activations(self._inputs(voxels))[1:]
        return Activations(logits, *rest,
                           predicted_residuals(voxels, logits) if residuals else None)

    def assess(self, voxels: np.ndarray) -> Assessment:
        """Probabilities of occupancy grids (as `grids`) and the rejector's decision on each."""
        return self._assess(self._inputs(voxels))

    def _inputs(self, voxels: np.ndarray) -> np.ndarray:
        """What the model reads of occupancy grids: the grids, or their point sets."""
        if self.points is None:
            return voxels
        return np.stack([grid_point_set(grid, self.points, np.random.default_rng(SAMPLING_SEED))
                         for grid in voxels])

    def _activations(self, inputs: np.ndarray, gate: bool = True) -> tuple[np.ndarray, ...]:
        """Probabilities, logits, features, the members' logits and the gate's (where it has one
        and `gate` asks for them) of the model's inputs, the logits averaged over the symmetries
        if the classifier is symmetric and the probabilities their softmax. An ensemble's
        probabilities are the mean of its members' and its logits their logarithm; the members'
        features stand side by side."""
        logits, features = zip(*(self._model_activations(model, inputs) for model in self.models),
                               strict=True)
        gate = (self._model_activations(self.gate, inputs)[0]
                if gate and self.gate is not None else None)
        if len(self.models) == 1:
            return softmax(logits[0], axis=1), logits[0], features[0], np.stack(logits), gate
        # Probabilities, not logits, are averaged: a member trained on clean shapes is as sure of
        # a corrupted one as of a clean one, and its logits would outvote the others'.
        probabilities = np.mean([softmax(member, axis=1) for member in logits], axis=0)
        return (probabilities, log_probabilities(probabilities),
                np.concatenate(features, axis=1), np.stack(logits), gate)

    def _model_activations(self, model, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.symmetric:
            return batched(activations_step, model, inputs, self.batch_size)[1:]
        copies = symmetry.all_symmetries(inputs)
        _, logits, features = batched(activations_step, model,
                                      copies.reshape(-1, *inputs.shape[1:]), self.batch_size)
        return tuple(a.reshape(symmetry.COUNT, len(inputs), -1).mean(axis=0)
                     for a in (logits, features))

    def _assess(self, inputs: np.ndarray) -> Assessment:
        needs_gate = self.rejector is not None and reads_gate(self.rejector.score)
        probabilities, *activations = self._activations(inputs, gate=needs_gate)
        softened = soften(probabilities, self.temperature)
        if self.rejector is None:
            return Assessment(softened, np.ones(len(inputs), bool), np.full(len(inputs), np.nan))
        if self.rejector.needs_residuals:  # the fit scores read grids: a point model refuses them
            activations.append(predicted_residuals(inputs, activations[0]))
        scores = self.rejector.scores(*activations)
        return Assessment(softened, self.rejector.passes(scores), scores)

    def _check_rejector(self) -> None:
        """A rejector made for another model is refused before it scores anything."""
        if self.rejector is None:
            return
        if self.rejector.symmetric != self.symmetric:
            fitted = "with" if self.rejector.symmetric else "without"
            raise InputError(f"the rejector was fitted {fitted} the symmetries, the classifier is "
                             f"symmetric={self.symmetric}")
        gaussians = self.rejector.gaussians
        width = sum(model.logits.in_features for model in self.models)
        if gaussians is not None and gaussians.means.shape[1] != width:
            raise InputError(f"the rejector's Gaussians have {gaussians.means.shape[1]} features, "
                             f"the model {width}")
        self.check_score(self.rejector.score)

    def check_score(self, score: str) -> None:
        """Refuse an open-set score (model.openset) that this classifier cannot give."""
        refusal = self.score_refusal(score)
        if refusal:
            raise InputError(refusal)

    def score_refusal(self, score: str) -> str | None:
        """Why this classifier cannot give an open-set score (or each score a combination
        joins), or None where it can."""
        return next(filter(None, map(self._part_refusal, score_parts(score))), None)

    def _part_refusal(self, score: str) -> str | None:
        if score == "energy" and len(self.models) > 1:
            return ("the energy score reads one net's logits; an ensemble's are the logarithm of "
                    "its mean probabilities (use max_softmax or mahalanobis)")
        if score == "mutual_information" and len(self.models) == 1:
            return ("the mutual_information score measures how an ensemble's members disagree; "
                    "one net has no members")
        if (score == "not_other" and self.gate is None
                and len(self.record["classes"]) != OTHER_INDEX + 1):
            return "the not_other score needs a model with an `other` class, or a gate"
        if score == FIT and self.points is not None:
            return "the fit score fits primitives to occupancy grids; this model reads point sets"
        return None


def predicted_residuals(voxels: np.ndarray, logits: np.ndarray) -> np.ndarray:
    """Each grid's fit residual (shapes.fitting.grid_residual) for the class its logits predict
    among the four."""
    return np.array([grid_residual(grid, CLASSES[c])
                     for grid, c in zip(voxels, predicted_class(logits), strict=True)])


def recipe_split(record: dict, split: str, size: int):
    """`size` shapes of a split of the dataset recipe a checkpoint was trained on (the training
    split never: the splits are disjoint random streams)."""
    from shapes.dataset import DatasetSpec, generate

    if split == "train":
        raise InputError("evaluating on the training split would not measure anything")
    spec = DatasetSpec.from_config(record["dataset"] | {"splits": {split: size}})
    return generate(spec)[split]


def soften(probabilities: np.ndarray, temperature: float) -> np.ndarray:
    """softmax(log(probabilities) / temperature): 1 leaves them, > 1 makes them less sure."""
    if temperature == 1.0:
        return probabilities
    scaled = log_probabilities(probabilities) / temperature
    scaled = np.exp(scaled - scaled.max(axis=1, keepdims=True))
    return scaled / scaled.sum(axis=1, keepdims=True)


def calibrate(classifier, size: int) -> dict:
    """Fit the temperature of a classifier (a Classifier, or one read alike: the geometric
    baseline) on `size` shapes of its recipe's validation split (the temperature it had is
    replaced, not refined); returns it with the calibration error before and after."""
    split = recipe_split(classifier.record, "val", size)
    classifier.temperature = 1.0
    raw = classifier.grids(split.voxels)
    classifier.temperature = fit_temperature(log_probabilities(raw), split.labels)
    return {"temperature": classifier.temperature, "n": len(split.labels),
            "ece_before": calibration(raw, split.labels)["ece"],
            "ece_after": calibration(soften(raw, classifier.temperature), split.labels)["ece"]}


def agreed_record(records) -> dict:
    """The record a classifier reads: its one checkpoint's, or an ensemble's first member's with
    `members` (their count), once the members are found to read the same grids into the same
    classes. The first member's dataset recipe stands for the ensemble's (its test split, the
    validation shapes a temperature or rejector is fitted on)."""
    first = _reading(records[0])
    for index, record in enumerate(records[1:], 1):
        for key, value in _reading(record).items():
            if value != first[key]:
                raise InputError(f"ensemble member {index} has {key} {value!r}, member 0 "
                                 f"{first[key]!r}")
    return records[0] if len(records) == 1 else records[0] | {"members": len(records)}


def check_gate(record: dict, gate: dict) -> None:
    """A gate must read the grids its ensemble reads, into the ensemble's classes and `other`."""
    reading, gate_reading = _reading(record), _reading(gate)
    expected = reading | {"classes": [*reading["classes"], OPEN_SET_CLASSES[OTHER_INDEX]]}
    for key, value in gate_reading.items():
        if value != expected[key]:
            raise InputError(f"the ensemble's gate has {key} {value!r}, it needs "
                             f"{expected[key]!r}")


def _reading(record: dict) -> dict:
    """What a checkpoint reads and answers: its input, voxelizer, grid and classes."""
    return {"input": record.get("input", GRIDS), "voxel": record["dataset"]["voxel"],
            "grid": record["grid"], "classes": record["classes"]}
