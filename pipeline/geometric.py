"""The geometric baseline: a classifier that learns nothing, for `checkpoint=geometric`.

Each of the four primitives is fitted to an object's points by the reconstruction's least squares
(`shapes.fitting.fit_primitive`), and the kind is chosen by its cost: the log of the fit's
RMS residual plus a penalty per free parameter of the kind (pose and sizes: a box has 9, a cylinder
or a cone 7, a sphere 4), so a shape that fits only a little better for having more freedom does
not win (a BIC-like choice). The probabilities are a softmax of minus the costs over a scale; both
constants were tuned on the generator's validation split only (`PENALTY`, `SCALE`). Clouds are
fitted in their own units (the residual's log makes the choice scale-free); an occupancy grid is
fitted through the centres of its occupied voxels.

`GeometricClassifier` has the call interface of `model.inference.Classifier`, so the pipeline and
the evaluation use it alike. It has no open-set rejector: a rejector scores a network's logits and
features.
"""

from dataclasses import dataclass

import numpy as np

from model.inference import BESIDE, Assessment
from pipeline import checks
from shapes import CLASSES, InputError
from shapes.dataset import DatasetSpec
from shapes.fitting import GRID_MAX_NFEV, GRID_POINTS, fit_primitive, subsample
from shapes.pointsets import voxel_centres
from shapes.voxelize import VoxelSpec

GEOMETRIC = "geometric"
# The pose and sizes a fit adjusts: position 3, then orientation and the kind's free sizes.
FREE_PARAMETERS = {"cube": 3 + 3 + 3, "cylinder": 3 + 2 + 2, "cone": 3 + 2 + 2, "sphere": 3 + 1}
# Tuned on 400 shapes of the default recipe's validation split, fitted through their grids:
# PENALTY maximises accuracy on a grid of 0 to 0.15 by 0.01 (0.930, against 0.928 without it;
# more costs boxes more than it gains cones), SCALE is the temperature of minimum log-loss there.
PENALTY = 0.01  # added to log(RMS residual) per free parameter
SCALE = 0.08  # log-residual units per logit


@dataclass(frozen=True)
class FitSpec:
    """How much work a fit does: at most `points` points (drawn with `seed`), at most `max_nfev`
    least-squares evaluations per first guess."""

    points: int = GRID_POINTS
    max_nfev: int = GRID_MAX_NFEV
    seed: int = 0

    def __post_init__(self):
        checks.count("points", self.points, least=10)
        checks.count("max_nfev", self.max_nfev)


def costs(points: np.ndarray, spec: FitSpec = FitSpec(), penalty: float = PENALTY) -> np.ndarray:
    """Per class (CLASSES order): log of the fit's RMS residual plus `penalty` per free
    parameter."""
    points = subsample(points, spec.points, spec.seed)
    # A residual of exactly 0 (points all on one plane, say) must not give an infinite log.
    floor = 1e-6 * max(float(np.ptp(points, axis=0).max()), 1e-12)
    residuals = np.array([fit_primitive(kind, points, max_nfev=spec.max_nfev).residual
                          for kind in CLASSES])
    return np.log(np.maximum(residuals, floor)) + penalty * np.array(
        [FREE_PARAMETERS[kind] for kind in CLASSES])


def record(spec: FitSpec) -> dict:
    """What the baseline is, in the shape of a training record. It was trained on nothing; the
    dataset is the default recipe (configs/dataset/thesis.yaml), whose generated validation and
    test splits the evaluation scores it on."""
    dataset = DatasetSpec().to_config()
    return {"model": {"name": GEOMETRIC, "free_parameters": FREE_PARAMETERS, "penalty": PENALTY,
                      "scale": SCALE, "points": spec.points, "max_nfev": spec.max_nfev},
            "grid": dataset["voxel"]["size"], "classes": list(CLASSES), "dataset": dataset,
            "data": None,
            "note": "no learning: least-squares fits of the four primitives; PENALTY and SCALE "
                    "tuned on the default recipe's validation split"}


class GeometricClassifier:
    """Primitives fitted to each cloud or grid, chosen by penalized residual (the module's
    docstring); called as a `model.inference.Classifier`."""

    def __init__(self, rejector=None, temperature: float = 1.0, spec: FitSpec = FitSpec()):
        if rejector not in (None, BESIDE):
            raise InputError("checkpoint=geometric takes no rejector (a rejector scores a "
                             "network's logits and features): use rejector=null")
        self.spec, self.temperature, self.rejector = spec, temperature, None
        self.record = record(spec)
        self.voxel = VoxelSpec(**self.record["dataset"]["voxel"])

    def __call__(self, clouds: list[np.ndarray]) -> Assessment:
        """Probabilities of point clouds (already in the "up" frame); every cloud is accepted."""
        probabilities = self._probabilities([np.asarray(points, float) for points in clouds])
        return Assessment(probabilities, np.ones(len(clouds), bool), np.full(len(clouds), np.nan))

    def grids(self, voxels: np.ndarray) -> np.ndarray:
        """Class probabilities of occupancy grids, softened by the temperature."""
        return self._probabilities([voxel_centres(grid) for grid in voxels])

    def _probabilities(self, clouds: list[np.ndarray]) -> np.ndarray:
        if not clouds:
            return np.zeros((0, len(CLASSES)))
        logits = -np.stack([costs(points, self.spec) for points in clouds]) / (
            SCALE * self.temperature)
        scaled = np.exp(logits - logits.max(axis=1, keepdims=True))
        return scaled / scaled.sum(axis=1, keepdims=True)
