"""Open-set rejection: scores of how much a grid looks like the classes a model was trained on, the
rejector that decides on them, and the figures that measure them.

Every score is higher for a more in-distribution grid:

- `max_softmax`: the top class probability (Hendrycks & Gimpel 2017);
- `energy`: the negative free energy T logsumexp(logits / T) (Liu et al. 2020);
- `mahalanobis`: minus the smallest Mahalanobis distance of the penultimate features to the class
  means, under one covariance shared by the classes (Lee et al. 2018);
- `not_other`: 1 - p(other), for a model trained with the negative class `other` (label 4), or
  of an ensemble's gate, a net so trained beside its members (model.checkpoint.gate_folder);
- `mutual_information`: minus the mutual information between an ensemble's prediction and its
  member, the entropy of the members' mean probabilities less the mean of their entropies: how
  much the members disagree (Lakshminarayanan et al. 2017, Depeweg et al. 2018).
- `fit`: how well the primitive of the predicted class fits the grid (shapes.fitting's
  `grid_residual`), read as a conformal p-value among reference shapes predicted that class:
  (1 + how many of them fit no better) / (1 + how many there are), its logarithm the score. It
  asks nothing of training data, so it holds for shapes of any family: a composite, a blob, two
  spheres fit no single primitive.

Several scores joined by `+` (`not_other+fit`, `not_other+mutual_information+fit`) are read
together: each as a conformal p-value among reference shapes (the fraction of them, itself
counted in, scoring no better), the sum of their logarithms the score (Fisher's combination):
low where any part finds the grid unlike the four.

Scores read the raw logits (temperature 1), so a rejector does not change when a classifier's
temperature is calibrated. A `Rejector` accepts a grid whose score reaches its threshold: the
quantile of in-distribution scores that rejects the target fraction of them; p-values are read
against `References`, in-distribution scores of shapes apart from those the threshold is fitted
on (the shapes the Gaussians are fitted on, for mahalanobis). Saved as
`rejector.json` beside a checkpoint, `model.inference.Classifier` loads it;

    python -m model.openset checkpoint=RUN score=mahalanobis target=0.05 [size=400]
        [symmetric=true] [out=DIR]

fits one on the checkpoint's recipe: the Gaussians and references on its training split, the
threshold on its validation split (`size` shapes each; with `clean=true` rendered without the
recipe's randomization, as its test split is), on the logits and features of the classifier read
as `symmetric` says (the rejector records it; a classifier read the other way refuses it).
"""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.special import logsumexp, softmax

from model.metrics import log_probabilities
from shapes import InputError
from shapes.atomic import write_json

REJECTOR_FILE = "rejector.json"
OTHER_INDEX = 4  # the negative class's label, after the four shapes


def _logits(logits) -> np.ndarray:
    logits = np.asarray(logits, float)
    if logits.ndim != 2 or not np.isfinite(logits).all():
        raise InputError(f"logits must be a finite (N x classes) array, got shape {logits.shape}")
    return logits


def max_softmax(logits) -> np.ndarray:
    """The top class probability of each row of logits."""
    return softmax(_logits(logits), axis=1).max(axis=1)


def energy(logits, temperature: float = 1.0) -> np.ndarray:
    """The negative free energy of each row of logits, T logsumexp(logits / T)."""
    if not temperature > 0:
        raise InputError(f"temperature must be > 0, got {temperature}")
    return temperature * logsumexp(_logits(logits) / temperature, axis=1)


def not_other(logits) -> np.ndarray:
    """1 - p(other) of a five-class model's logits."""
    logits = _logits(logits)
    if logits.shape[1] != OTHER_INDEX + 1:
        raise InputError(f"not_other needs a model with an `other` output (5 classes), got "
                         f"{logits.shape[1]}")
    return 1 - softmax(logits, axis=1)[:, OTHER_INDEX]


@dataclass(frozen=True)
class Gaussians:
    """Class-conditional Gaussians of features with a shared covariance: the class means
    (classes x features) and the precision, the covariance's inverse (features x features)."""

    means: np.ndarray
    precision: np.ndarray

    @classmethod
    def fit(cls, features, labels, shrinkage: float = 0.1) -> "Gaussians":
        """Means and covariance of in-distribution features. The covariance is shrunk towards its
        mean variance by `shrinkage` (0..1): ReLU features have dead units and there are fewer
        shapes than a full-rank covariance of a few hundred features needs."""
        features, labels = np.asarray(features, float), np.asarray(labels)
        if features.ndim != 2 or labels.shape != (len(features),):
            raise InputError(f"features must be (N x D) with one label each, got "
                             f"{features.shape} and {labels.shape}")
        if not 0 <= shrinkage <= 1:
            raise InputError(f"shrinkage must lie in 0..1, got {shrinkage}")
        classes = np.unique(labels)
        if len(classes) == 0 or not np.array_equal(classes, np.arange(classes.max() + 1)):
            raise InputError(f"every class 0..{labels.max(initial=0)} needs features, got "
                             f"{classes.tolist()}")
        means = np.stack([features[labels == c].mean(axis=0) for c in classes])
        centred = features - means[labels]
        covariance = centred.T @ centred / len(features)
        target = np.trace(covariance) / len(covariance) * np.eye(len(covariance))
        return cls(means, np.linalg.pinv((1 - shrinkage) * covariance + shrinkage * target,
                                         hermitian=True))

    def distances(self, features) -> np.ndarray:
        """Mahalanobis distance of each row of features to each class mean (N x classes)."""
        features = np.asarray(features, float)
        if features.ndim != 2 or features.shape[1] != self.means.shape[1]:
            raise InputError(f"features must be (N x {self.means.shape[1]}), got "
                             f"{features.shape}")
        offsets = features[:, None, :] - self.means[None]
        squared = np.einsum("ncd,de,nce->nc", offsets, self.precision, offsets)
        return np.sqrt(np.maximum(squared, 0))


def mahalanobis(features, gaussians: Gaussians) -> np.ndarray:
    """Minus the smallest Mahalanobis distance of each row of features to a class mean."""
    return -gaussians.distances(features).min(axis=1)


def mutual_information(members) -> np.ndarray:
    """Minus the mutual information of each grid from its members' logits (members x N x
    classes): 0 where they agree, down to minus the log of their number."""
    members = np.asarray(members, float)
    if members.ndim != 3 or not np.isfinite(members).all():
        raise InputError("members' logits must be a finite (members x N x classes) array, got "
                         f"shape {members.shape}")
    probabilities = softmax(members, axis=2)
    mean = probabilities.mean(axis=0)
    return _entropy(probabilities).mean(axis=0) - _entropy(mean)


def _entropy(probabilities: np.ndarray) -> np.ndarray:
    return -(probabilities * log_probabilities(probabilities)).sum(axis=-1)


@dataclass(frozen=True)
class References:
    """In-distribution scores that a combined score's p-values are read against: per score it
    combines (`scores`), their sorted values; for `fit`, per class, the sorted fit residuals of
    the shapes predicted that class (`residuals`; None where `fit` is not combined)."""

    scores: dict[str, np.ndarray]
    residuals: tuple[np.ndarray, ...] | None = None

    @classmethod
    def fit(cls, scores: dict, logits=None, residuals=None) -> "References":
        """From in-distribution shapes' scores (name: values) and, for `fit`, their logits (the
        prediction) and fit residuals. Every class needs a shape predicted it."""
        sorted_scores = {name: np.sort(_scores(values, f"{name} scores"))
                         for name, values in scores.items()}
        if residuals is None:
            return cls(sorted_scores)
        predicted, residuals = predicted_class(logits), _scores(residuals, "fit residuals")
        if residuals.shape != predicted.shape:
            raise InputError(f"one fit residual per grid: {len(residuals)} for {len(predicted)}")
        missing = [c for c in range(OTHER_INDEX) if not np.any(predicted == c)]
        if missing:
            raise InputError(f"no reference shape was predicted class {missing[0]}: fit "
                             f"references need shapes of every class (a larger size)")
        return cls(sorted_scores,
                   tuple(np.sort(residuals[predicted == c]) for c in range(OTHER_INDEX)))

    def p_values(self, name: str, values) -> np.ndarray:
        """Per grid: the fraction of the references (itself counted in) whose score `name` is at
        most its own."""
        if name not in self.scores:
            raise InputError(f"these references hold no {name} scores")
        lower = np.searchsorted(self.scores[name], _scores(values, f"{name} scores"), "right")
        return (1 + lower) / (1 + len(self.scores[name]))

    def fit_p_values(self, logits, residuals) -> np.ndarray:
        """Per grid: the fraction of its predicted class's references (itself counted in) whose
        residual is at least its own."""
        if self.residuals is None:
            raise InputError("these references hold no fit residuals")
        predicted, residuals = predicted_class(logits), _scores(residuals, "fit residuals")
        worse = np.array([len(self.residuals[c]) - np.searchsorted(self.residuals[c], r)
                          for c, r in zip(predicted, residuals, strict=True)])
        sizes = np.array([len(self.residuals[c]) for c in predicted])
        return (1 + worse) / (1 + sizes)

    def names(self) -> set[str]:
        """The scores these references serve."""
        return set(self.scores) | ({FIT} if self.residuals is not None else set())

    def to_record(self) -> dict:
        record = {"scores": {name: values.tolist() for name, values in self.scores.items()}}
        if self.residuals is not None:
            record["residuals"] = [r.tolist() for r in self.residuals]
        return record

    @classmethod
    def from_record(cls, record: dict) -> "References":
        residuals = record.get("residuals")
        return cls({name: np.array(values, float) for name, values in record["scores"].items()},
                   None if residuals is None else tuple(np.array(r, float) for r in residuals))


def predicted_class(logits) -> np.ndarray:
    """The class each row of logits predicts among the four (an `other` output ignored)."""
    return _logits(logits)[:, :OTHER_INDEX].argmax(axis=1)


LOGIT_SCORES = {"max_softmax": max_softmax, "energy": energy, "not_other": not_other}
FIT = "fit"  # reads the grids' fit residuals (Activations.residuals)
SCORES = (*LOGIT_SCORES, "mahalanobis", "mutual_information", FIT)


def score_parts(name: str) -> tuple[str, ...]:
    """The scores a score's name combines, joined by `+` ("not_other+fit"); a plain score is its
    one part."""
    parts = tuple(str(name).split("+"))
    for part in parts:
        if part not in SCORES:
            raise InputError(f"unknown score {part!r} (known: {', '.join(SCORES)}; or several "
                             f"joined by +)")
    if len(set(parts)) < len(parts):
        raise InputError(f"the score {name!r} names one score twice")
    return parts


def check_score(name: str) -> str:
    score_parts(name)
    return name


def needs_references(name: str) -> bool:
    """Whether a score is read as p-values among reference shapes: a combination, or `fit`."""
    parts = score_parts(name)
    return len(parts) > 1 or FIT in parts


def reads_residuals(name: str) -> bool:
    return FIT in score_parts(name)


def reads_gate(name: str) -> bool:
    """Whether a score reads an ensemble's gate (not_other, alone or combined)."""
    return "not_other" in score_parts(name)


def score_of(name: str, logits, features, gaussians: Gaussians | None = None,
             members=None, gate=None, residuals=None,
             references: References | None = None) -> np.ndarray:
    """The score `name` of each grid from its logits, penultimate features, members' logits,
    gate's logits and fit residuals (model.inference.Activations). A combination, or `fit`, is
    the sum of the logarithms of its parts' p-values among the `references`."""
    if not needs_references(name):
        return _plain_score(name, logits, features, gaussians, members, gate)
    if references is None:
        raise InputError(f"the {name} score needs references (in-distribution scores)")
    total = np.zeros(len(_logits(logits)))
    for part in score_parts(name):
        if part == FIT:
            if residuals is None:
                raise InputError(f"the {name} score needs the grids' fit residuals")
            total += np.log(references.fit_p_values(logits, residuals))
        else:
            total += np.log(references.p_values(part, _plain_score(part, logits, features,
                                                                    gaussians, members, gate)))
    return total


def _plain_score(name: str, logits, features, gaussians, members, gate) -> np.ndarray:
    """A score of SCORES but `fit`, read off the activations."""
    if name == "mahalanobis":
        if gaussians is None:
            raise InputError("the mahalanobis score needs Gaussians fitted on features")
        return mahalanobis(features, gaussians)
    if name == "mutual_information":
        if members is None:
            raise InputError("the mutual_information score needs the members' logits")
        return mutual_information(members)
    if name == "not_other" and gate is not None:
        return not_other(gate)
    return LOGIT_SCORES[name](logits)


def _scores(values, name: str) -> np.ndarray:
    values = np.asarray(values, float)
    if values.ndim != 1 or len(values) == 0 or not np.isfinite(values).all():
        raise InputError(f"{name} must be a non-empty list of finite scores")
    return values


def strict_fraction(name: str, value: float) -> float:
    """`value`, a rate strictly between 0 and 1 (a false-rejection target), as a float."""
    if not 0 < value < 1:
        raise InputError(f"{name} must lie strictly between 0 and 1, got {value}")
    return float(value)


def threshold_at(in_scores, false_rejection: float = 0.05) -> float:
    """The threshold that rejects (score below it) the fraction `false_rejection` of in-distribution
    scores, rounded down to whole scores: the k-th smallest score, k = floor(fraction * n)."""
    in_scores = np.sort(_scores(in_scores, "in-distribution scores"))
    rejected = int(np.floor(strict_fraction("false_rejection", false_rejection) * len(in_scores)
                            + 1e-9))  # 0.05 * 100 is 5, not 4.999...
    return float(in_scores[rejected])


def auroc(in_scores, out_scores) -> float:
    """The probability that an in-distribution score exceeds an out-of-distribution one, ties
    counted half (the Mann-Whitney U statistic over the pairs)."""
    in_scores = _scores(in_scores, "in-distribution scores")
    out_scores = _scores(out_scores, "out-of-distribution scores")
    out_sorted = np.sort(out_scores)
    below = np.searchsorted(out_sorted, in_scores, side="left")
    tied = np.searchsorted(out_sorted, in_scores, side="right") - below
    return float((below.sum() + tied.sum() / 2) / (len(in_scores) * len(out_scores)))


def rejection_at(in_scores, out_scores, false_rejection: float = 0.05) -> float:
    """The fraction of out-of-distribution scores rejected by the threshold that rejects the
    fraction `false_rejection` of in-distribution ones."""
    threshold = threshold_at(in_scores, false_rejection)
    return float(np.mean(_scores(out_scores, "out-of-distribution scores") < threshold))


@dataclass(frozen=True)
class Rejector:
    """Accepts a grid whose `score` (one of SCORES, or several joined by `+`) is at least
    `threshold`; `mahalanobis` scores with its `gaussians`, a combination or `fit` with its
    `references`. `symmetric`: whether it was fitted on logits and features averaged over
    model.symmetry's symmetries (a classifier must read them the same way). `clean`: whether its
    threshold was set on validation shapes rendered without the recipe's randomization (what it
    was fitted on, recorded; it scores alike)."""

    score: str
    threshold: float
    target_false_rejection: float
    gaussians: Gaussians | None = None
    symmetric: bool = False
    references: References | None = None
    clean: bool = False

    def __post_init__(self):
        parts = score_parts(self.score)
        if ("mahalanobis" in parts) != (self.gaussians is not None):
            raise InputError("a rejector has Gaussians if and only if its score reads "
                             "mahalanobis")
        if needs_references(self.score) != (self.references is not None):
            raise InputError("a rejector has references if and only if its score is fit or a "
                             "combination")
        if self.references is not None and self.references.names() != set(parts):
            raise InputError(f"a {self.score} rejector's references serve "
                             f"{'+'.join(sorted(self.references.names()))}")
        strict_fraction("target_false_rejection", self.target_false_rejection)

    @property
    def needs_residuals(self) -> bool:
        """Whether the score reads the grids' fit residuals (Activations.residuals)."""
        return reads_residuals(self.score)

    @classmethod
    def fit(cls, score: str, in_scores, target_false_rejection: float = 0.05,
            gaussians: Gaussians | None = None, symmetric: bool = False,
            references: References | None = None, clean: bool = False) -> "Rejector":
        """The rejector of `score` that rejects the fraction `target_false_rejection` of these
        in-distribution scores (held out from what the Gaussians or references were fitted
        on)."""
        return cls(score, threshold_at(in_scores, target_false_rejection),
                   target_false_rejection, gaussians, symmetric, references, clean)

    def scores(self, logits, features, members=None, gate=None, residuals=None) -> np.ndarray:
        """The score of each grid from its logits, its penultimate features, its members' logits,
        its gate's and its fit residual (model.inference.Activations)."""
        return score_of(self.score, logits, features, self.gaussians, members, gate, residuals,
                        self.references)

    def passes(self, scores) -> np.ndarray:
        """Whether each score reaches the threshold."""
        return np.asarray(scores) >= self.threshold

    def accepts(self, logits, features, members=None, gate=None, residuals=None) -> np.ndarray:
        """Whether each grid is accepted as one of the model's classes."""
        return self.passes(self.scores(logits, features, members, gate, residuals))

    def to_record(self) -> dict:
        record = {"score": self.score, "threshold": self.threshold,
                  "target_false_rejection": self.target_false_rejection,
                  "symmetric": self.symmetric, "clean": self.clean}
        if self.gaussians is not None:
            record["gaussians"] = {"means": self.gaussians.means.tolist(),
                                   "precision": self.gaussians.precision.tolist()}
        if self.references is not None:
            record["references"] = self.references.to_record()
        return record

    @classmethod
    def from_record(cls, record: dict) -> "Rejector":
        try:
            gaussians, references = record.get("gaussians"), record.get("references")
            return cls(record["score"], float(record["threshold"]),
                       float(record["target_false_rejection"]),
                       None if gaussians is None else Gaussians(np.array(gaussians["means"], float),
                                                                np.array(gaussians["precision"],
                                                                         float)),
                       bool(record.get("symmetric", False)),
                       None if references is None else References.from_record(references),
                       bool(record.get("clean", False)))
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            raise InputError(f"not a rejector record: {type(error).__name__} {error}") from None

    def save(self, folder) -> Path:
        """Write `folder`/rejector.json atomically; returns its path."""
        path = Path(folder) / REJECTOR_FILE
        write_json(path, self.to_record())
        return path

    @classmethod
    def load(cls, path) -> "Rejector":
        """From a rejector.json, or the one in a folder."""
        path = Path(path)
        path = path / REJECTOR_FILE if path.is_dir() else path
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError) as error:
            raise InputError(f"{path}: cannot read a rejector ({error})") from None
        try:
            return cls.from_record(record)
        except InputError as error:
            raise InputError(f"{path}: {error}") from None


def fit_for_checkpoint(checkpoint, score: str, target: float = 0.05, size: int = 400,
                       symmetric: bool = True, clean: bool = False) -> Rejector:
    """A rejector for a checkpoint read `symmetric` or not (model.inference.Classifier), fitted on
    `size` shapes of its recipe: the threshold on the validation split, the Gaussians
    (mahalanobis) and references (fit, a combination) on the training split, so that the
    threshold is set on shapes they were not fitted on. Shapes of the negative class are left
    out. `clean`: the validation shapes are rendered without the recipe's randomization (as its
    test split is), the training shapes as the recipe renders them."""
    return fit_rejectors(checkpoint, [score], target, size, symmetric, clean)[score]


def fit_rejectors(checkpoint, scores, target: float = 0.05, size: int = 400,
                  symmetric: bool = True, clean: bool = False) -> dict[str, Rejector]:
    """A rejector per score, as fit_for_checkpoint fits one, from one set of shapes: each split
    generated, and its activations (and fits) computed, once for all of them."""
    from dataclasses import replace

    from model.inference import Classifier
    from shapes.dataset import DatasetSpec, generate

    parts = {score: score_parts(score) for score in scores}
    strict_fraction("target", target)
    classifier = Classifier(checkpoint, rejector=None, symmetric=symmetric)
    for score in scores:
        classifier.check_score(score)
    on_train = any("mahalanobis" in parts[s] or needs_references(s) for s in scores)
    spec = DatasetSpec.from_config(classifier.record["dataset"] | {
        "splits": {"val": size} | ({"train": size} if on_train else {})})
    if clean:
        spec = replace(spec, randomize=replace(spec.randomize, splits=tuple(
            split for split in spec.randomize.splits if split != "val")))
    data = generate(spec)
    residuals = any(map(reads_residuals, scores))

    def known(split):
        """Activations and labels of a split's shapes of the four classes."""
        keep = data[split].labels < OTHER_INDEX
        return (classifier.activations(data[split].voxels[keep], residuals=residuals),
                data[split].labels[keep])

    train = known("train") if on_train else None
    val, _ = known("val")
    fitted = (Gaussians.fit(train[0].features, train[1])
              if any("mahalanobis" in parts[s] for s in scores) else None)
    rejectors = {}
    for score in scores:
        gaussians = fitted if "mahalanobis" in parts[score] else None
        references = None
        if needs_references(score):
            logits, features, members, gate, fits = train[0]
            references = References.fit(
                {part: _plain_score(part, logits, features, gaussians, members, gate)
                 for part in parts[score] if part != FIT},
                logits, fits if FIT in parts[score] else None)
        logits, features, members, gate, fits = val
        rejectors[score] = Rejector.fit(
            score, score_of(score, logits, features, gaussians, members, gate, fits, references),
            target, gaussians, classifier.symmetric, references, clean)
    return rejectors


def main(argv=None) -> None:
    import argparse
    import sys

    from model.checkpoint import resolve

    parser = argparse.ArgumentParser(
        description="Fit an open-set rejector for a checkpoint (model.openset's docstring).",
        usage="python -m model.openset checkpoint=RUN score=mahalanobis target=0.05 "
              "[size=400] [symmetric=true] [clean=false] [out=DIR]")
    parser.add_argument("settings", nargs="*", metavar="KEY=VALUE")
    settings = {"checkpoint": "default", "score": "mahalanobis", "target": "0.05", "size": "400",
                "symmetric": "true", "clean": "false", "out": None}
    try:
        for item in parser.parse_args(argv).settings:
            key, sep, value = item.partition("=")
            if not sep or key not in settings:
                raise InputError(f"expected KEY=VALUE with KEY one of {', '.join(settings)}, "
                                 f"got {item!r}")
            settings[key] = value
        try:
            target, size = float(settings["target"]), int(settings["size"])
        except ValueError as error:
            raise InputError(f"target must be a number and size an integer ({error})") from None
        if size < 2:
            raise InputError(f"size must be an integer >= 2, got {size}")
        strict_fraction("target", target)
        for key in ("symmetric", "clean"):
            if settings[key] not in ("true", "false"):
                raise InputError(f"{key} must be true or false, got {settings[key]!r}")
        rejector = fit_for_checkpoint(settings["checkpoint"], settings["score"], target, size,
                                      settings["symmetric"] == "true", settings["clean"] == "true")
        out = Path(settings["out"]) if settings["out"] else resolve(settings["checkpoint"])
        out.mkdir(parents=True, exist_ok=True)
        path = rejector.save(out)
    except InputError as error:
        sys.exit(f"error: {error}")
    shapes = "clean validation shapes" if rejector.clean else "validation shapes"
    print(f"{rejector.score}: threshold {rejector.threshold:.6g} rejects "
          f"{rejector.target_false_rejection:.0%} of the {shapes}; {path}")


if __name__ == "__main__":
    main()
