"""The geometric baseline: primitives named by their fits, the penalty on flexible shapes, and
`checkpoint=geometric` through the classifier factory and evaluate.py."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from model.inference import Classifier, calibrate, recipe_split, soften
from pipeline import geometric
from pipeline.classify import load_classifier
from pipeline.geometric import FitSpec, GeometricClassifier, costs
from shapes import CLASSES, InputError
from shapes.dataset import DatasetSpec
from shapes.fitting import Fit
from shapes.primitives import Primitive
from shapes.rendering import render_shape
from shapes.voxelize import voxelize
from tests.helpers import REPO, run_script

DIMS = {"cube": [0.20, 0.12, 0.06], "cylinder": [0.08, 0.08, 0.20], "cone": [0.12, 0.12, 0.16],
        "sphere": [0.10, 0.10, 0.10]}


def scanned_side(kind: str, seed: int) -> np.ndarray:
    """Noisy points of the half of a tilted primitive that faces +x, as one view sees it."""
    rng = np.random.default_rng(seed)
    rotation = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    primitive = Primitive(kind, np.array(DIMS[kind]), rotation, np.array([0.3, -0.1, 0.2]))
    points = primitive.sample_surface(2000, rng)
    side = points[points[:, 0] > primitive.translation[0]]
    return side + rng.normal(scale=0.001, size=side.shape)


@pytest.mark.parametrize("kind", CLASSES)
def test_one_side_of_each_primitive_is_named_right(kind):
    probabilities = GeometricClassifier()([scanned_side(kind, seed) for seed in range(2)])[0]
    assert [CLASSES[i] for i in probabilities.argmax(axis=1)] == [kind, kind]
    assert np.allclose(probabilities.sum(axis=1), 1)


def test_generated_partial_views_are_named_right_as_clouds_and_as_grids():
    spec = DatasetSpec()
    samples = [render_shape(kind, np.random.default_rng(seed), spec)
               for kind in CLASSES for seed in range(3)]
    classifier = load_classifier("geometric")
    truth = [sample.label for sample in samples]
    from_clouds = classifier([sample.points for sample in samples]).probabilities.argmax(axis=1)
    from_grids = classifier.grids(np.stack([s.voxels for s in samples])).argmax(axis=1)
    # Partial views can be ambiguous (a box's one face, a cone's base): most are named right.
    assert np.mean(from_clouds == truth) >= 10 / 12 and np.mean(from_grids == truth) >= 10 / 12


def test_at_equal_residuals_the_shape_with_fewer_free_parameters_wins(monkeypatch):
    monkeypatch.setattr(geometric, "PENALTY", 0.01)
    monkeypatch.setattr(geometric, "fit_primitive",
                        lambda kind, points, max_nfev: Fit(None, 0.002))
    cost = costs(np.zeros((20, 3)), penalty=geometric.PENALTY)
    assert CLASSES[int(np.argmin(cost))] == "sphere"
    assert cost[CLASSES.index("cube")] > cost[CLASSES.index("cylinder")] > cost[
        CLASSES.index("sphere")]


def test_a_sphere_cap_stays_a_sphere():
    """A shallow cap is nearly as well fitted by a cone or a cylinder as by the sphere."""
    rng = np.random.default_rng(4)
    points = Primitive("sphere", np.full(3, 0.12), np.eye(3), np.zeros(3)).sample_surface(
        4000, rng)
    cap = points[points[:, 2] > 0.04]
    cap = cap + rng.normal(scale=0.001, size=cap.shape)
    assert CLASSES[int(np.argmin(costs(cap)))] == "sphere"


def test_grids_and_clouds_through_the_factory():
    classifier = load_classifier("geometric", rejector=None)
    assert isinstance(classifier, GeometricClassifier)
    assert classifier.record["model"]["name"] == "geometric" and classifier.rejector is None
    assert classifier.record["classes"] == list(CLASSES)
    assert DatasetSpec.from_config(classifier.record["dataset"]) == DatasetSpec()
    sphere = scanned_side("sphere", 0)
    assessment = classifier([sphere, scanned_side("cube", 0)])
    assert assessment.probabilities.shape == (2, 4) and assessment.accepted.all()
    assert np.isnan(assessment.scores).all()
    grid = voxelize(sphere, classifier.voxel)
    assert CLASSES[int(classifier.grids(grid[None])[0].argmax())] == "sphere"
    # A higher temperature makes it less confident, as the networks' does.
    sure = classifier.grids(grid[None])[0].max()
    classifier.temperature = 4.0
    assert classifier.grids(grid[None])[0].max() < sure
    assert isinstance(load_classifier("default", rejector=None), Classifier)


def test_bad_settings_are_refused():
    with pytest.raises(InputError, match="takes no rejector"):
        load_classifier("geometric", rejector="rejector.json")
    with pytest.raises(InputError, match="points"):
        FitSpec(points=0)
    with pytest.raises(InputError, match="empty"):
        GeometricClassifier().grids(np.zeros((1, 8, 8, 8), np.uint8))


@pytest.mark.slow  # evaluate.py in a subprocess
def test_evaluate_scores_the_geometric_baseline(tmp_path):
    run = tmp_path / "run"
    result = run_script(REPO / "evaluate.py", "checkpoint=geometric", "synthetic.test_size=8",
                        "synthetic.scenes=1", "calibration_size=8", f"hydra.run.dir={run}",
                        cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["checkpoint"] == "geometric"
    assert metrics["test"]["n"] == 8 and metrics["test"]["accuracy"] >= 0.5
    assert metrics["scenes"]["n_objects"] == 3
    assert "test: accuracy" in result.stdout and (run / "report.md").is_file()


def test_calibrating_the_baseline_softens_it_as_its_own_temperature_does():
    """evaluate.py's calibrate fits the baseline's temperature like a network's, and the
    probabilities it scores after are those the baseline gives at that temperature."""
    baseline = GeometricClassifier()
    fitted = calibrate(baseline, 24)
    assert baseline.temperature == fitted["temperature"] != 1.0 and fitted["n"] == 24
    split = recipe_split(baseline.record, "val", 6)  # fitted shape by shape: a few tell
    at_one = GeometricClassifier().grids(split.voxels)
    assert np.allclose(soften(at_one, fitted["temperature"]), baseline.grids(split.voxels),
                       atol=1e-6)
