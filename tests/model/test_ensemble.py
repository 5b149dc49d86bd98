"""model.ensemble: several checkpoints read as one classifier, their probabilities averaged and
softened by the temperature stored with them."""

import json
import shutil

import jax
import numpy as np
import pytest
from flax import nnx
from scipy.special import softmax

from model import build_model
from model import checkpoint as ckpt
from model.ensemble import make_ensemble
from model.inference import Classifier, calibrate
from model.openset import Gaussians, Rejector, fit_for_checkpoint, mutual_information, not_other
from pipeline.classify import load_classifier
from shapes import InputError
from tests.helpers import run_module


def _saved(folder, model, record):
    ckpt.save(folder, 1, {"model": nnx.state(model)}, record)
    return folder


@pytest.fixture(scope="module")
def members(tmp_path_factory):
    """Two checkpoints of the shipped net's architecture: its first model as shipped, and the same
    with every weight perturbed, so that the two answer differently."""
    root = tmp_path_factory.mktemp("members")
    model, record = ckpt.load_members("default")[0]
    first = _saved(root / "first", model, record)
    rng = np.random.default_rng(0)
    state = nnx.state(model, nnx.Param)
    nnx.update(model, jax.tree.map(
        lambda w: w * (1 + 0.3 * rng.standard_normal(w.shape)).astype(w.dtype), state))
    return first, _saved(root / "second", model, record), record


@pytest.fixture(scope="module")
def gate(members, tmp_path_factory):
    """A net of the members' architecture with the `other` output too (untrained: a gate's
    reading is tested, not its judgement), and the record of a recipe with `other`."""
    _, _, record = members
    model = build_model(record["model"], grid=record["grid"], num_classes=5, rngs=nnx.Rngs(3))
    dataset = record["dataset"] | {"proportions": record["dataset"]["proportions"] | {"other": 6}}
    return _saved(tmp_path_factory.mktemp("gate") / "gate", model, record | {
        "classes": [*record["classes"], "other"], "dataset": dataset})


def _grids(count: int) -> np.ndarray:
    centred = np.indices((30, 30, 30)) - 14.5
    ball = ((centred**2).sum(axis=0) < 100).astype(np.uint8)
    box = np.zeros((30, 30, 30), np.uint8)
    box[5:25, 8:22, 3:12] = 1
    speckle = (np.random.default_rng(1).random((30, 30, 30)) < 0.05).astype(np.uint8)
    return np.stack([ball, box, speckle][:count])


def test_an_ensemble_averages_its_members_probabilities_and_sets_their_features_side_by_side(
        members, tmp_path):
    first, second, _ = members
    metrics = make_ensemble(tmp_path / "both", [first, second], test_size=8, calibration_size=8)
    assert json.loads((tmp_path / "both" / ckpt.ENSEMBLE_FILE).read_text()) == {
        "members": ["member_0", "member_1"]}
    assert [m["source"] for m in metrics["members"]] == [str(first), str(second)]
    assert metrics["test_size"] == 8 and 0 <= metrics["test_accuracy"] <= 1
    assert json.loads((tmp_path / "both" / "metrics.json").read_text()) == metrics

    grids = _grids(3)
    for symmetric in (False, True):
        one, two = (Classifier(m, rejector=None, symmetric=symmetric) for m in (first, second))
        assert not np.allclose(one.grids(grids), two.grids(grids), atol=1e-2)  # they differ
        both = Classifier(tmp_path / "both", temperature=1.0, rejector=None, symmetric=symmetric)
        mean = (one.grids(grids) + two.grids(grids)) / 2
        assert np.allclose(both.grids(grids), mean, atol=1e-6)
        logits, features, member_logits, *_ = both.activations(grids)
        assert np.array_equal(member_logits, np.stack([one.activations(grids).logits,
                                                       two.activations(grids).logits]))
        assert np.allclose(softmax(logits, axis=1), mean, atol=1e-6)
        assert np.array_equal(features, np.concatenate([one.activations(grids)[1],
                                                        two.activations(grids)[1]], axis=1))
    assert both.record["members"] == 2


def test_each_member_weighs_alike_and_an_ensemble_has_no_energy_score(members, tmp_path):
    """A member listed twice counts twice in the mean; the energy score needs one net's logits."""
    first, second, _ = members
    make_ensemble(tmp_path / "three", [first, second, first], test_size=4, calibration_size=8)
    both = Classifier(tmp_path / "three", temperature=1.0, rejector=None, symmetric=False)
    one, two = (Classifier(m, rejector=None, symmetric=False) for m in (first, second))
    grids = _grids(3)
    assert np.allclose(both.grids(grids), (2 * one.grids(grids) + two.grids(grids)) / 3,
                       atol=1e-6)
    with pytest.raises(InputError, match="energy score reads one net's logits"):
        Classifier(tmp_path / "three", rejector=Rejector("energy", 0.0, 0.05, symmetric=True))


def test_an_ensemble_carries_its_temperature_and_every_reader_applies_it(members, tmp_path):
    first, second, _ = members
    metrics = make_ensemble(tmp_path / "both", [first, second], test_size=4, calibration_size=16)
    stored = json.loads((tmp_path / "both" / ckpt.CALIBRATION_FILE).read_text())
    assert stored == metrics["calibration"] and stored["n"] == 16
    temperature = stored["temperature"]
    assert temperature > 0 and temperature != pytest.approx(1, abs=1e-3)
    grids = _grids(3)
    raw = Classifier(tmp_path / "both", temperature=1.0, rejector=None).grids(grids)
    read = Classifier(tmp_path / "both", rejector=None)
    assert read.temperature == temperature
    assert np.allclose(read.grids(grids), softmax(np.log(np.maximum(raw, 1e-30)) / temperature,
                                                  axis=1), atol=1e-5)
    assert load_classifier(tmp_path / "both", None, True).temperature == temperature
    # Refitting (evaluate.py's calibrate) starts from the raw probabilities, not the softened.
    assert calibrate(read, 16)["temperature"] == pytest.approx(temperature, rel=1e-4)
    assert Classifier(first, rejector=None).temperature == 1.0  # no calibration.json


@pytest.mark.parametrize("stored, message", [
    ("{", "unreadable calibration"),
    ('{"temperature": -1}', "temperature must be a positive number, got -1"),
    ('{"temperature": "hot"}', "temperature must be a positive number, got 'hot'"),
])
def test_a_broken_calibration_is_named_in_one_line(members, tmp_path, stored, message):
    folder = shutil.copytree(members[0], tmp_path / "net")
    (folder / ckpt.CALIBRATION_FILE).write_text(stored)
    with pytest.raises(InputError, match=message) as error:
        Classifier(folder, rejector=None)
    assert "\n" not in str(error.value)


def test_the_members_disagreement_is_an_ensembles_open_set_score(members, tmp_path):
    first, second, _ = members
    make_ensemble(tmp_path / "both", [first, second], test_size=4, calibration_size=8)
    with pytest.raises(InputError, match="one net has no members"):
        fit_for_checkpoint(first, "mutual_information", size=8)
    rejector = fit_for_checkpoint(tmp_path / "both", "mutual_information", size=16)
    both = Classifier(tmp_path / "both", rejector=rejector)
    grids = _grids(3)
    member_logits = both.activations(grids).members
    disagreement = mutual_information(member_logits)
    assert np.all(disagreement <= 1e-9) and np.all(disagreement >= -np.log(2) - 1e-9)
    assessed = both.assess(grids)
    assert np.allclose(assessed.scores, disagreement)
    assert np.array_equal(assessed.accepted, disagreement >= rejector.threshold)


def test_a_gate_gives_an_ensemble_its_not_other_score_and_names_no_class(members, gate,
                                                                        tmp_path):
    first, second, _ = members
    make_ensemble(tmp_path / "plain", [first, second], test_size=4, calibration_size=8)
    plain = Classifier(tmp_path / "plain", rejector=None)
    with pytest.raises(InputError, match="needs a model with an `other` class, or a gate"):
        fit_for_checkpoint(tmp_path / "plain", "not_other", size=8)
    metrics = make_ensemble(tmp_path / "gated", [first, second], test_size=4, calibration_size=8,
                            gate=gate, rejector_size=16)
    assert json.loads((tmp_path / "gated" / ckpt.ENSEMBLE_FILE).read_text()) == {
        "members": ["member_0", "member_1"], "gate": "gate"}
    assert metrics["gate"]["source"] == str(gate)
    assert metrics["rejector"]["score"] == "not_other" and metrics["rejector"]["size"] == 16
    gated = Classifier(tmp_path / "gated")  # its rejector.json, beside it
    assert gated.rejector.score == "not_other"
    assert gated.rejector.threshold == metrics["rejector"]["threshold"]
    grids = _grids(3)
    assert np.allclose(gated.grids(grids), plain.grids(grids), atol=1e-6)  # the class: the members'
    activations = gated.activations(grids)
    assert np.allclose(activations.gate, Classifier(gate, rejector=None).activations(grids).logits,
                       atol=1e-5)
    assert plain.activations(grids).gate is None
    assessed = gated.assess(grids)
    assert np.allclose(assessed.scores, not_other(activations.gate), atol=1e-6)
    assert np.array_equal(assessed.accepted, assessed.scores >= gated.rejector.threshold)
    assert np.allclose(assessed.probabilities, plain.assess(grids).probabilities, atol=1e-6)


def test_a_gate_that_reads_other_classes_is_refused(members, tmp_path):
    first, second, _ = members
    with pytest.raises(InputError, match="the ensemble's gate has classes") as error:
        make_ensemble(tmp_path / "never", [first, second], test_size=4, calibration_size=8,
                      gate=first)
    assert "\n" not in str(error.value) and not (tmp_path / "never").exists()
    (tmp_path / "odd").mkdir()
    (tmp_path / "odd" / ckpt.ENSEMBLE_FILE).write_text(json.dumps(
        {"members": [str(first)], "gate": 3}))
    with pytest.raises(InputError, match="`gate` must be a folder, got 3"):
        Classifier(tmp_path / "odd")


def test_a_rejector_must_have_the_ensembles_feature_width(members, tmp_path):
    first, second, _ = members
    make_ensemble(tmp_path / "both", [first, second], test_size=4, calibration_size=8)
    width = Classifier(first, rejector=None).activations(_grids(1))[1].shape[1]
    one_member = Rejector("mahalanobis", 0.0, 0.05, Gaussians(np.zeros((4, width)),
                                                              np.eye(width)), symmetric=True)
    with pytest.raises(InputError, match=f"{width} features, the model {2 * width}"):
        Classifier(tmp_path / "both", rejector=one_member)


def test_members_that_read_other_grids_or_classes_are_refused(members, tmp_path):
    first, _, record = members
    model = ckpt.load_classifier(first)[0]
    renamed = _saved(tmp_path / "renamed", model, record | {"classes": ["a", "b", "c", "d"]})
    (tmp_path / "odd").mkdir()
    (tmp_path / "odd" / ckpt.ENSEMBLE_FILE).write_text(json.dumps(
        {"members": [str(first), str(renamed)]}))
    with pytest.raises(InputError, match="ensemble member 1 has classes"):
        Classifier(tmp_path / "odd")
    magnified = record | {"dataset": record["dataset"] | {
        "voxel": record["dataset"]["voxel"] | {"scale": "magnify"}}}
    with pytest.raises(InputError, match="ensemble member 1 has voxel"):
        make_ensemble(tmp_path / "never", [first, _saved(tmp_path / "magnified", model,
                                                         magnified)],
                      test_size=4, calibration_size=8)
    assert not (tmp_path / "never").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".never")] == []


@pytest.mark.parametrize("listing, message", [
    ("{", "unreadable ensemble"),
    ('{"members": []}', "must be a non-empty list"),
    ('{"members": ["gone"]}', "no checkpoint in"),
    ('["member_0"]', "lists its `members` in an object"),
])
def test_a_broken_ensemble_is_named_in_one_line(tmp_path, listing, message):
    (tmp_path / ckpt.ENSEMBLE_FILE).write_text(listing)
    with pytest.raises(InputError, match=message) as error:
        Classifier(tmp_path)
    assert "\n" not in str(error.value)


def test_making_an_ensemble_refuses_what_it_cannot_make(members, tmp_path):
    first, second, _ = members
    with pytest.raises(InputError, match="at least two members"):
        make_ensemble(tmp_path / "one", [first])
    make_ensemble(tmp_path / "both", [first, second], test_size=4, calibration_size=8)
    with pytest.raises(InputError, match="is an ensemble: name its members"):
        make_ensemble(tmp_path / "nested", [tmp_path / "both", first])
    with pytest.raises(InputError, match="is an ensemble: read it with"):
        ckpt.load_classifier(tmp_path / "both")
    done = run_module("model.ensemble", str(tmp_path / "both"), str(first), str(second),
                      cwd=tmp_path)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [f"error: {tmp_path / 'both'} exists: name a new "
                                                "folder for the ensemble, or replace it"]


def test_an_ensemble_replaced_may_be_made_of_its_own_members(members, tmp_path):
    first, second, _ = members
    make_ensemble(tmp_path / "both", [first, second], test_size=4, calibration_size=8)
    before = Classifier(tmp_path / "both", rejector=None).activations(_grids(2))[0]
    done = run_module("model.ensemble", str(tmp_path / "both"), str(tmp_path / "both" / "member_1"),
                      str(tmp_path / "both" / "member_0"), "--test-size=4",
                      "--calibration-size=8", "--replace", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "2 members, test accuracy" in done.stdout
    after = Classifier(tmp_path / "both", rejector=None).activations(_grids(2))[0]
    assert np.allclose(after, before, atol=1e-5)  # the same members, in the other order
    assert sorted(p.name for p in tmp_path.iterdir()) == ["both"]
