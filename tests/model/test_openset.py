"""Open-set scores, the rejector and its figures on hand-made logits and features with known
answers; the rejector fitted for a checkpoint and loaded by the classifier."""

import json
import shutil

import numpy as np
import pytest

from model import checkpoint as ckpt
from model.inference import Classifier, recipe_split
from model.openset import (
    REJECTOR_FILE,
    Gaussians,
    References,
    Rejector,
    auroc,
    energy,
    fit_for_checkpoint,
    mahalanobis,
    max_softmax,
    mutual_information,
    not_other,
    rejection_at,
    score_of,
    threshold_at,
)
from shapes import InputError
from tests.helpers import run_module


def _one_line(error) -> str:
    message = str(error.value)
    assert "\n" not in message
    return message


def test_auroc_counts_pairs_won_and_ties_half():
    assert auroc([5, 6, 7], [1, 2, 3]) == 1.0
    assert auroc([1, 2, 3], [5, 6, 7]) == 0.0
    assert auroc([2, 2, 2], [2, 2]) == 0.5
    # Pairs (in, out): (1, 2) lost, (1, 3) lost, (2, 2) a tie, (2, 3) lost.
    assert auroc([1, 2], [2, 3]) == pytest.approx(0.125)
    with pytest.raises(InputError, match="non-empty list of finite scores"):
        auroc([], [1.0])


def test_the_threshold_rejects_exactly_the_target_fraction():
    scores = np.random.default_rng(0).permutation(100).astype(float)
    assert threshold_at(scores, 0.05) == 5.0
    assert np.sum(scores < threshold_at(scores, 0.07)) == 7
    assert rejection_at(scores, np.arange(10.0), 0.05) == 0.5
    rejector = Rejector.fit("energy", scores, 0.05)
    assert rejector.threshold == 5.0 and rejector.passes(scores).sum() == 95


def test_softmax_energy_and_other_scores_of_known_logits():
    assert max_softmax([[0, 0, 0, 0]]) == pytest.approx([0.25])
    assert max_softmax([[np.log(3), 0]]) == pytest.approx([0.75])
    assert energy([[0, 0, 0, 0]]) == pytest.approx([np.log(4)])
    assert energy([[2, 2]], temperature=2) == pytest.approx([2 * (1 + np.log(2))])
    assert not_other([[0, 0, 0, 0, 0]]) == pytest.approx([0.8])
    with pytest.raises(InputError, match="needs a model with an `other` output"):
        not_other([[0, 0, 0, 0]])


def test_the_members_mutual_information_is_their_disagreement():
    sure, other_sure, unsure = [20.0, 0, 0, 0], [0, 20.0, 0, 0], [0.0, 0, 0, 0]
    agreeing, disagreeing = [[sure], [sure]], [[sure], [other_sure]]
    assert mutual_information(agreeing) == pytest.approx([0], abs=1e-6)
    assert mutual_information(disagreeing) == pytest.approx([-np.log(2)], abs=1e-6)
    # Members equally unsure of the same classes agree: unsure, but not in disagreement.
    assert mutual_information([[unsure], [unsure], [unsure]]) == pytest.approx([0], abs=1e-9)
    both = np.array([[sure, sure], [sure, other_sure]])  # members x grids x classes
    assert mutual_information(both) == pytest.approx([0, -np.log(2)], abs=1e-6)
    with pytest.raises(InputError, match="needs the members' logits"):
        score_of("mutual_information", [sure], None)
    with pytest.raises(InputError, match=r"members x N x classes"):
        mutual_information([sure])


def test_mahalanobis_distances_to_two_clusters_with_a_shared_covariance():
    # Four points about each mean: the covariance is diag(1, 4) exactly.
    offsets = np.array([[1, 0], [-1, 0], [0, 2], [0, -2]]) * np.sqrt(2)
    means = np.array([[0.0, 0.0], [10.0, 0.0]])
    features = np.concatenate([means[0] + offsets, means[1] + offsets])
    gaussians = Gaussians.fit(features, np.repeat([0, 1], 4), shrinkage=0.0)
    assert np.allclose(gaussians.means, means)
    assert np.allclose(gaussians.precision, np.diag([1, 0.25]))
    assert np.allclose(gaussians.distances([[5, 0], [0, 4]]), [[5, 5], [2, np.hypot(10, 2)]])
    assert np.allclose(mahalanobis([[10, 0], [5, 0], [0, 4]], gaussians), [0, -5, -2])
    # Shrunk all the way, the covariance is the mean variance (2.5) in every direction.
    assert np.allclose(Gaussians.fit(features, np.repeat([0, 1], 4), shrinkage=1.0).precision,
                       np.eye(2) / 2.5)
    with pytest.raises(InputError, match=r"every class 0\.\.2 needs features"):
        Gaussians.fit(features, np.repeat([0, 2], 4))


def test_a_rejector_survives_its_json_record(tmp_path):
    rng = np.random.default_rng(1)
    features, labels = rng.normal(size=(40, 3)), np.repeat([0, 1, 2, 3], 10)
    gaussians = Gaussians.fit(features, labels)
    rejector = Rejector.fit("mahalanobis", mahalanobis(features, gaussians), 0.1, gaussians)
    again = Rejector.from_record(json.loads(json.dumps(rejector.to_record())))
    assert (again.score, again.threshold, again.target_false_rejection) == (
        "mahalanobis", rejector.threshold, 0.1)
    assert np.array_equal(again.gaussians.means, gaussians.means)
    assert np.array_equal(again.gaussians.precision, gaussians.precision)
    loaded = Rejector.load(rejector.save(tmp_path))
    probe = rng.normal(size=(20, 3)) * 2
    assert np.array_equal(loaded.accepts(None, probe), rejector.accepts(None, probe))
    plain = Rejector.fit("max_softmax", [0.5, 0.9, 0.99], 0.5)
    assert Rejector.from_record(plain.to_record()) == plain
    (tmp_path / "bad.json").write_text('{"score": "energy"}')
    with pytest.raises(InputError, match=r"bad\.json: not a rejector record"):
        Rejector.load(tmp_path / "bad.json")


def test_bad_score_names_and_targets_are_one_line_errors():
    with pytest.raises(InputError, match="unknown score 'entropy'") as error:
        Rejector.fit("entropy", [1.0, 2.0])
    assert "max_softmax" in _one_line(error)
    for target in (0.0, 1.0, 1.5, -0.1):
        with pytest.raises(InputError, match="must lie strictly between 0 and 1") as error:
            Rejector.fit("energy", [1.0, 2.0], target)
        _one_line(error)
    with pytest.raises(InputError, match="if and only if its score reads mahalanobis"):
        Rejector("mahalanobis", 0.0, 0.05)


def test_p_values_rank_a_grid_among_the_references_and_combinations_add_their_logarithms():
    # Three references predicted cube, one cylinder, one cone, one sphere; an `other` output is
    # not a class a grid is predicted.
    logits = np.c_[np.eye(4)[[0, 0, 0, 1, 2, 3]], np.full(6, 9.0)]
    references = References.fit({"not_other": [0.8, 0.2, 0.5, 1, 1, 1]}, logits,
                                [0.6, 0.2, 0.4, 1.0, 1.0, 1.0])
    assert references.residuals[0].tolist() == [0.2, 0.4, 0.6]
    assert references.names() == {"not_other", "fit"}
    probe = np.eye(4)[[0, 0, 0, 1]]
    # (1 + references fitting no better) / (1 + references): a grid that fits worse than all
    # three cube references gets the least, 1/4; one on a par with the cylinder's, all of it.
    p = references.fit_p_values(probe, [0.1, 0.5, 0.9, 1.0])
    assert p.tolist() == [1.0, 0.5, 0.25, 1.0]
    # Other scores, higher for in-distribution: (1 + references at most as high) / (1 + all).
    assert references.p_values("not_other", [0.1, 0.5, 1.0]).tolist() == [1 / 7, 3 / 7, 1.0]
    gate = np.c_[np.zeros((4, 4)), np.log([4 / 9, 4 / 9, 36, 36])]  # not_other .9 .9 .1 .1
    combined = score_of("not_other+fit", probe, None, gate=gate, residuals=[0.1, 0.5, 0.9, 1.0],
                        references=references)
    assert np.allclose(combined, np.log(p) + np.log([4 / 7, 4 / 7, 1 / 7, 1 / 7]))
    assert np.allclose(score_of("fit", probe, None, residuals=[0.1, 0.5, 0.9, 1.0],
                                references=references), np.log(p))
    ranked = References.fit({"max_softmax": [0.5, 0.7, 0.9], "energy": [1.0, 2.0, 3.0]})
    sure = np.log([[9.0, 1, 1, 1], [1.0, 1, 1, 1]])  # max softmax 0.75 and 0.25
    assert np.allclose(score_of("max_softmax+energy", sure, None, references=ranked),
                       np.log([3 / 4, 1 / 4]) + np.log([3 / 4, 2 / 4]))  # energy 2.48, 1.39


def test_scores_references_and_rejectors_are_checked():
    for name, message in (("entropy", "unknown score 'entropy'"),
                          ("not_other+entropy", "unknown score 'entropy'"),
                          ("fit+fit", "names one score twice")):
        with pytest.raises(InputError, match=message) as error:
            score_of(name, np.eye(4), None)
        _one_line(error)
    with pytest.raises(InputError, match="no reference shape was predicted class 2") as error:
        References.fit({}, np.eye(4)[[0, 1, 3]], [0.1, 0.2, 0.3])
    _one_line(error)
    with pytest.raises(InputError, match="one fit residual per grid"):
        References.fit({}, np.eye(4), [0.1, 0.2])
    with pytest.raises(InputError, match="needs references"):
        score_of("fit", np.eye(4), None)
    references = References.fit({}, np.eye(4), [0.1, 0.2, 0.3, 0.4])
    with pytest.raises(InputError, match="needs the grids' fit residuals"):
        score_of("fit", np.eye(4), None, references=references)
    with pytest.raises(InputError, match="references if and only if its score is fit or a comb"):
        Rejector("fit", -1.0, 0.05)
    with pytest.raises(InputError, match="references if and only if"):
        Rejector("max_softmax", 0.5, 0.05, references=references)
    with pytest.raises(InputError, match=r"a not_other\+fit rejector's references serve fit"):
        Rejector("not_other+fit", -1.0, 0.05, references=references)
    with pytest.raises(InputError, match="hold no not_other scores"):
        references.p_values("not_other", [0.5])
    rejector = Rejector.fit("fit", np.log([0.6, 0.8, 1.0]), 0.3, references=references)
    again = Rejector.from_record(json.loads(json.dumps(rejector.to_record())))
    assert again.needs_residuals and again.threshold == rejector.threshold
    assert [r.tolist() for r in again.references.residuals] == [[0.1], [0.2], [0.3], [0.4]]
    probe = np.eye(4)[[0, 3]]  # a cube fitting better than its one reference (p 1), a sphere
    assert again.accepts(probe, None, residuals=[0.05, 0.9]).tolist() == [True, False]  # worse


@pytest.fixture(scope="module")
def checkpoint_copy(tmp_path_factory):
    """The shipped checkpoint, copied: rejectors are written beside the copy."""
    folder = tmp_path_factory.mktemp("checkpoint") / "default"
    shutil.copytree(ckpt.PRETRAINED / "default", folder)
    return folder


@pytest.mark.slow
def test_a_rejector_fitted_for_a_checkpoint_is_loaded_beside_it(checkpoint_copy, tmp_path):
    done = run_module("model.openset", f"checkpoint={checkpoint_copy}", "score=mahalanobis",
                      "target=0.1", "size=24", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    saved = Rejector.load(checkpoint_copy / REJECTOR_FILE)
    width = 180 * len(Classifier(checkpoint_copy, rejector=None).models)  # side by side
    assert saved.score == "mahalanobis" and saved.gaussians.means.shape == (4, width)
    assert saved.symmetric  # fitted as the classifier reads it by default

    speckle = (np.random.default_rng(0).random((3, 30, 30, 30)) < 0.05).astype(np.uint8)
    judged = Classifier(checkpoint_copy).assess(speckle)
    plain = Classifier(checkpoint_copy, rejector=None)
    assert np.array_equal(judged.probabilities, plain.grids(speckle))
    assert np.array_equal(judged.accepted, judged.scores >= saved.threshold)
    assert plain.assess(speckle).accepted.all() and np.isnan(plain.assess(speckle).scores).all()

    narrow = Rejector("mahalanobis", 0.0, 0.05, Gaussians(np.zeros((4, 3)), np.eye(3)),
                      symmetric=True)
    with pytest.raises(InputError, match=f"Gaussians have 3 features, the model {width}"):
        Classifier(checkpoint_copy, rejector=narrow)
    failed = run_module("model.openset", f"checkpoint={checkpoint_copy}", "score=entropy",
                        cwd=tmp_path)
    assert failed.returncode == 1 and failed.stderr.strip().startswith("error: unknown score")
    failed = run_module("model.openset", f"checkpoint={checkpoint_copy}", "target=1.5",
                        cwd=tmp_path)
    assert failed.returncode == 1 and failed.stderr.strip() == (
        "error: target must lie strictly between 0 and 1, got 1.5")


@pytest.mark.slow
def test_a_fit_rejector_is_fitted_for_a_checkpoint_and_read_by_its_classifier(checkpoint_copy,
                                                                            tmp_path):
    done = run_module("model.openset", f"checkpoint={checkpoint_copy}", "score=not_other+fit",
                      "size=40", "clean=true", f"out={tmp_path / 'fit'}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "of the clean validation shapes" in done.stdout
    saved = Rejector.load(tmp_path / "fit")
    assert saved.score == "not_other+fit" and len(saved.references.residuals) == 4
    assert saved.clean
    # The references are the training split's shapes of the four classes, apart from the
    # validation shapes the threshold was set on.
    assert sum(map(len, saved.references.residuals)) == len(saved.references.scores[
        "not_other"]) <= 40
    judged = Classifier(checkpoint_copy, rejector=saved)
    grids = recipe_split(judged.record, "test", 12).voxels
    assessment = judged.assess(grids)
    activations = Classifier(checkpoint_copy, rejector=None).activations(grids, residuals=True)
    assert np.all(activations.residuals > 0)
    assert np.allclose(assessment.scores, saved.scores(*activations))
    assert np.array_equal(assessment.accepted, assessment.scores >= saved.threshold)


@pytest.mark.slow
def test_a_threshold_set_on_clean_shapes_lies_above_one_set_on_randomized_ones():
    """The recipe's validation split is randomized (remnants, occluders, neighbours' fragments):
    the gate doubts more of those views of the four, so 5 % of them lie lower than 5 % of the
    same split rendered clean."""
    randomized = fit_for_checkpoint("default", "not_other", 0.05, 60)
    clean = fit_for_checkpoint("default", "not_other", 0.05, 60, clean=True)
    assert clean.clean and not randomized.clean
    assert clean.threshold > randomized.threshold
