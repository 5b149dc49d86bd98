import itertools
import json
import os
import shutil

import numpy as np
import pytest
from omegaconf import OmegaConf

from model import checkpoint as ckpt
from model import training
from model.metrics import score
from model.training import augment, make_optimizer, train_and_evaluate
from shapes import CLASSES, InputError
from tests.helpers import compose_config


def smoke_config(tmp_path, *overrides) -> dict:
    config = compose_config("train", "experiment=smoke", f"data.cache={tmp_path}/cache",
                            *overrides)
    return OmegaConf.to_container(config, resolve=True)


def test_augmentations_are_symmetries_of_the_square_about_up():
    rng = np.random.default_rng(0)
    voxels = (rng.random((32, 6, 6, 6)) < 0.2).astype(np.uint8)
    out = augment(voxels, rng, flip=True, rotate=True)
    def symmetries(v):
        return [np.rot90(m, k, axes=(0, 1)) for m in (v, v[::-1]) for k in range(4)]

    for before, after in zip(voxels, out, strict=True):
        assert any(np.array_equal(after, s) for s in symmetries(before))
        # z (up) is never moved: each horizontal layer keeps its occupancy
        assert before.sum(axis=(0, 1)).tolist() == after.sum(axis=(0, 1)).tolist()
    assert not np.array_equal(out, voxels)
    assert np.array_equal(augment(voxels, rng, flip=False, rotate=False), voxels)


def test_point_set_augmentations_are_the_grids_symmetries():
    from shapes.voxelize import VoxelSpec, voxelize

    rng = np.random.default_rng(4)
    sets = rng.normal(0, 1, (16, 40, 3)).astype(np.float32)
    sets -= sets.mean(axis=1, keepdims=True)  # the voxelizer centres grids on the mass
    spec = VoxelSpec(size=10)
    turned = augment(sets, np.random.default_rng(5), flip=True, rotate=True)
    grids = augment(np.stack([voxelize(s, spec) for s in sets]), np.random.default_rng(5),
                    flip=True, rotate=True)
    assert np.array_equal(np.stack([voxelize(s, spec) for s in turned]), grids)
    assert np.array_equal(turned[..., 2], sets[..., 2])  # up stays up
    assert not np.array_equal(turned, sets)


def test_score_counts_the_confusion_matrix():
    probabilities = np.array([[0.9, 0.1], [0.2, 0.8], [0.6, 0.4], [0.3, 0.7]])
    result = score(probabilities, np.array([0, 1, 1, 1]))
    assert result["accuracy"] == 0.75
    assert result["confusion"] == [[1, 0], [1, 2]]
    assert result["loss"] == pytest.approx(-np.mean(np.log([0.9, 0.8, 0.4, 0.7])))


def test_optimizer_schedules_and_names():
    _, constant = make_optimizer({"name": "adam", "learning_rate": 0.01}, 100, 10)
    _, cosine = make_optimizer({"name": "adam", "learning_rate": 0.01, "schedule": "cosine"},
                               100, 10)
    _, warm = make_optimizer({"name": "adamw", "learning_rate": 0.01, "weight_decay": 1e-4,
                              "schedule": "warmup_cosine", "warmup_epochs": 2}, 100, 10)
    assert float(constant(50)) == pytest.approx(0.01)
    assert float(cosine(0)) == pytest.approx(0.01) and float(cosine(100)) == pytest.approx(0)
    assert float(warm(0)) == 0 and float(warm(20)) == pytest.approx(0.01)
    with pytest.raises(InputError, match="unknown optimizer 'rmsprop'"):
        make_optimizer({"name": "rmsprop", "learning_rate": 0.01}, 10, 1)
    with pytest.raises(InputError, match="unknown schedule 'step'"):
        make_optimizer({"name": "adam", "learning_rate": 0.01, "schedule": "step"}, 10, 1)


def test_a_run_writes_metrics_checkpoints_and_tensorboard(tmp_path):
    metrics = train_and_evaluate(smoke_config(tmp_path), tmp_path / "run")
    saved = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert saved == json.loads(json.dumps(metrics))
    for key in ("val_accuracy", "test_accuracy", "epochs", "steps", "wall_s",
                "train_samples_per_s", "time_to_target_s", "confusion", "seed", "versions"):
        assert key in saved
    assert saved["epochs"] == 1 and saved["steps"] == 4
    assert np.array(saved["confusion"]).sum() == 32
    assert 0 <= saved["test_accuracy"] <= 1
    assert ckpt.latest_step(tmp_path / "run" / "checkpoints" / "last") == 4
    assert ckpt.read_record(tmp_path / "run" / "checkpoints" / "best")["model"]["name"] == "thesis"
    events = list((tmp_path / "run" / "tb").glob("events.out.tfevents.*"))
    assert events
    from tensorboardX.proto import event_pb2

    tags = set()
    for path in events:
        data = path.read_bytes()
        position = 0
        while position < len(data):  # TFRecord: length, crc, payload, crc
            length = int.from_bytes(data[position:position + 8], "little")
            event = event_pb2.Event.FromString(data[position + 12:position + 12 + length])
            tags |= {value.tag for value in event.summary.value}
            position += 16 + length
    assert {"train/loss", "train/accuracy", "train/learning_rate", "val/loss", "val/accuracy",
            "test/confusion", "hparams/test_accuracy"} <= tags


@pytest.mark.slow
def test_a_dataset_with_negative_shapes_trains_a_five_class_model(tmp_path):
    metrics = train_and_evaluate(smoke_config(tmp_path, "proportions=open_set"), tmp_path / "run")
    assert metrics["classes"] == [*CLASSES, "other"]
    assert np.array(metrics["confusion"]).shape == (5, 5)
    model, record = ckpt.load_classifier(tmp_path / "run")
    assert record["classes"] == metrics["classes"]
    assert model(np.zeros((2, 30, 30, 30), np.float32)).shape == (2, 5)


@pytest.mark.slow
def test_resume_ends_with_the_metrics_of_an_uninterrupted_run(tmp_path, monkeypatch):
    config = smoke_config(tmp_path, "train.epochs=2")
    straight = train_and_evaluate(config, tmp_path / "straight")

    real_save = ckpt.save

    def save_then_stop(folder, step, state, record):
        real_save(folder, step, state, record)
        if folder.name == "last":
            raise KeyboardInterrupt

    monkeypatch.setattr(training.ckpt, "save", save_then_stop)
    with pytest.raises(KeyboardInterrupt):
        train_and_evaluate(config, tmp_path / "resumed")
    assert not (tmp_path / "resumed" / "metrics.json").exists()
    monkeypatch.setattr(training.ckpt, "save", real_save)
    resumed = train_and_evaluate(config | {"train": config["train"] | {"resume": True}},
                                 tmp_path / "resumed")
    for key in ("val_accuracy", "test_accuracy", "test_loss", "epochs", "steps", "confusion"):
        assert resumed[key] == straight[key], key
    assert [h["val_loss"] for h in resumed["history"]] == \
        [h["val_loss"] for h in straight["history"]]


@pytest.mark.slow
def test_the_same_seed_gives_the_same_metrics(tmp_path):
    first = train_and_evaluate(smoke_config(tmp_path), tmp_path / "a")
    second = train_and_evaluate(smoke_config(tmp_path), tmp_path / "b")
    assert first["history"][0]["val_loss"] == second["history"][0]["val_loss"]
    assert first["confusion"] == second["confusion"]


def test_bad_runs_are_named_and_leave_the_run_folder_alone(tmp_path):
    with pytest.raises(InputError, match=r"train.resume: no checkpoint"):
        train_and_evaluate(smoke_config(tmp_path, "train.resume=true"), tmp_path / "empty")
    assert not (tmp_path / "empty").exists()
    train_and_evaluate(smoke_config(tmp_path), tmp_path / "run")
    before = sorted(p.name for p in (tmp_path / "run").rglob("*"))
    with pytest.raises(InputError, match=r"holds model .*thesis.*the config asks for .*voxnet"):
        train_and_evaluate(smoke_config(tmp_path, "train.resume=true", "model=voxnet"),
                           tmp_path / "run")
    with pytest.raises(InputError, match=r"train.batch_size=100 is larger than the training"):
        train_and_evaluate(smoke_config(tmp_path, "train.batch_size=100"), tmp_path / "run")
    assert sorted(p.name for p in (tmp_path / "run").rglob("*")) == before


def test_a_second_training_into_a_held_run_folder_is_refused(tmp_path):
    from shapes.atomic import held_alone

    with (held_alone(tmp_path / "run", "training"),
          pytest.raises(InputError, match=r"run is in use by another training")):
        train_and_evaluate(smoke_config(tmp_path), tmp_path / "run")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [".lock"]


POINTNET = ("model=pointnet", "model.points=64", "model.shared=[16,32]", "model.head=[16]")


@pytest.mark.slow
def test_a_pointnet_run_trains_on_points_and_its_checkpoint_classifies_clouds(tmp_path):
    from model.inference import Classifier
    from shapes.dataset import load_points

    metrics = train_and_evaluate(smoke_config(tmp_path, *POINTNET), tmp_path / "run")
    assert metrics["epochs"] == 1 and np.array(metrics["confusion"]).sum() == 32
    record = ckpt.read_record(tmp_path / "run" / "checkpoints" / "best")
    assert record["input"] == {"kind": "points", "points": 64,
                               "normalisation": record["dataset"]["voxel"],
                               "units": "half the grid's side, about the grid's centre"}
    [data] = (tmp_path / "cache").iterdir()
    points, offsets, _, _ = load_points(data, "test")
    clouds = [points[start:stop] for start, stop in itertools.pairwise(offsets)]
    classifier = Classifier(tmp_path / "run", rejector=None)
    assessment = classifier(clouds[:5])
    assert assessment.probabilities.shape == (5, 4)
    np.testing.assert_allclose(assessment.probabilities.sum(axis=1), 1, rtol=1e-5)
    voxels = np.load(data / "test.npz")["voxels"][:5]
    assert classifier.grids(voxels).shape == (5, 4)
    assert classifier.activations(voxels)[1].shape == (5, 16)
    assert "this model reads point sets" in classifier.score_refusal("max_softmax+fit")


def test_a_point_model_names_a_dataset_without_points(tmp_path):
    _dataset(tmp_path / "data", np.zeros((8, 30, 30, 30), np.uint8), np.zeros(8, int))
    with pytest.raises(InputError, match=r"has no points \(train_points\.npz\): generate it "
                                         r"with points, python -m shapes\.generate out=.* "
                                         r"format=both"):
        train_and_evaluate(smoke_config(tmp_path, f"data.dir={tmp_path}/data", *POINTNET),
                           tmp_path / "run")


def _dataset(folder, voxels, labels):
    from shapes import CLASSES

    folder.mkdir()
    (folder / "dataset.yaml").write_text("seed: 0\n")
    for split in ("train", "val", "test"):
        np.savez(folder / f"{split}.npz", voxels=voxels, labels=labels, classes=np.array(CLASSES))


@pytest.mark.parametrize(("voxels", "labels", "message"), [
    (np.zeros((8, 30, 30, 20), np.uint8), np.zeros(8, int), "voxels must be N x s x s x s"),
    (np.zeros((8, 30, 30, 30), np.uint8), np.full(8, 7), r"labels must lie in 0\.\.3"),
    (np.zeros((8, 30, 30, 30), np.uint8), np.zeros(5, int), "5 labels for 8 grids"),
])
def test_malformed_datasets_are_named(tmp_path, voxels, labels, message):
    _dataset(tmp_path / "data", voxels, labels)
    with pytest.raises(InputError, match=message):
        train_and_evaluate(smoke_config(tmp_path, f"data.dir={tmp_path}/data"), tmp_path / "run")
    with pytest.raises(InputError, match="not a complete dataset"):
        train_and_evaluate(smoke_config(tmp_path, f"data.dir={tmp_path}"), tmp_path / "run")


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """A finished two-epoch smoke run, to copy and damage."""
    tmp_path = tmp_path_factory.mktemp("smoke")
    train_and_evaluate(smoke_config(tmp_path, "train.epochs=2"), tmp_path / "run")
    return tmp_path


def _best_step(metrics: dict) -> int:
    """The step of the first epoch with the run's best validation accuracy (which epoch that is
    depends on the CPU's float rounding, so the tests read it from the run)."""
    top = max(epoch["val_accuracy"] for epoch in metrics["history"])
    return next(epoch["step"] for epoch in metrics["history"] if epoch["val_accuracy"] == top)


def test_resume_after_a_kill_while_saving_the_last_checkpoint(smoke_run, tmp_path, monkeypatch):
    config = smoke_config(smoke_run, "train.epochs=2")
    straight = json.loads((smoke_run / "run" / "metrics.json").read_text())
    real_save = ckpt.save

    def killed_while_saving_last(folder, step, state, record):
        if folder.name == "last" and step == 8:  # epoch 2: its best is saved, last/8 is not
            (folder / f"{step}.orbax-checkpoint-tmp" / "state").mkdir(parents=True)
            raise KeyboardInterrupt
        real_save(folder, step, state, record)

    monkeypatch.setattr(training.ckpt, "save", killed_while_saving_last)
    with pytest.raises(KeyboardInterrupt):
        train_and_evaluate(config, tmp_path / "resumed")
    assert ckpt.latest_step(tmp_path / "resumed" / "checkpoints" / "best") == _best_step(straight)
    monkeypatch.setattr(training.ckpt, "save", real_save)
    resumed = train_and_evaluate(config | {"train": config["train"] | {"resume": True}},
                                 tmp_path / "resumed")
    for key in ("val_accuracy", "test_accuracy", "test_loss", "epochs", "steps", "confusion"):
        assert resumed[key] == straight[key], key
    assert not list((tmp_path / "resumed" / "checkpoints").rglob("*.orbax-checkpoint-tmp*"))


def _largest_file(folder):
    return max((p for p in folder.rglob("*") if p.is_file()), key=lambda p: p.stat().st_size)


def _copy_run(smoke_run, tmp_path):
    shutil.copytree(smoke_run / "run", tmp_path / "run")
    return tmp_path / "run"


def test_a_checkpoint_overwritten_in_place_is_named_on_resume(smoke_run, tmp_path):
    run = _copy_run(smoke_run, tmp_path)
    damaged = _largest_file(run / "checkpoints" / "last" / "8" / "state")
    data = bytearray(damaged.read_bytes())
    data[len(data) // 2] ^= 0xFF
    damaged.write_bytes(data)
    metrics = (run / "metrics.json").read_text()
    config = smoke_config(smoke_run, "train.epochs=3", "train.resume=true")
    with pytest.raises(InputError, match=f"{damaged}.*checksum"):
        train_and_evaluate(config, run)
    assert (run / "metrics.json").read_text() == metrics


@pytest.mark.parametrize("checkpoint", ["smoke", "pretrained"])
def test_a_truncated_checkpoint_is_named_by_load_classifier(smoke_run, tmp_path, checkpoint):
    if checkpoint == "smoke":  # with checksums
        folder = _copy_run(smoke_run, tmp_path) / "checkpoints" / "best"
    else:  # the shipped ensemble's first member
        folder = tmp_path / "default"
        shutil.copytree(ckpt.member_folders("default")[0], folder)
    damaged = _largest_file(folder)
    os.truncate(damaged, damaged.stat().st_size // 2)
    with pytest.raises(InputError, match=str(folder)) as error:
        ckpt.load_classifier(folder)
    assert "\n" not in str(error.value)


def test_checkpoints_without_checksums_still_load(smoke_run, tmp_path):
    folder = _copy_run(smoke_run, tmp_path) / "checkpoints" / "best"
    for checksums in folder.rglob(ckpt.CHECKSUMS):
        checksums.unlink()
    straight = json.loads((smoke_run / "run" / "metrics.json").read_text())
    assert ckpt.load_classifier(folder)[1]["step"] == _best_step(straight)


def test_a_non_finite_training_loss_stops_the_run(smoke_run, tmp_path, monkeypatch):
    real_step = training.train_step

    def diverging_step(model, optimizer, voxels, labels):
        loss, accuracy = real_step(model, optimizer, voxels, labels)
        return loss * float("nan"), accuracy

    monkeypatch.setattr(training, "train_step", diverging_step)
    with pytest.raises(InputError, match=r"^training loss is nan at epoch 1 step 0$"):
        train_and_evaluate(smoke_config(smoke_run), tmp_path / "run")
    assert not (tmp_path / "run" / "metrics.json").exists()
    assert ckpt.latest_step(tmp_path / "run" / "checkpoints" / "last") is None


@pytest.mark.parametrize(("override", "message"), [
    ("optim.learning_rate=-1", r"optim.learning_rate=-1 must be a number > 0"),
    ("optim.learning_rate=nan", r"optim.learning_rate=nan must be a number > 0"),
    ("optim.learning_rate=inf", r"optim.learning_rate=inf must be a number > 0"),
    ("train.epochs=0", r"train.epochs=0 must be an integer >= 1"),
    ("train.epochs=1.5", r"train.epochs=1.5 must be an integer >= 1"),
    ("train.log_every=0", r"train.log_every=0 must be an integer >= 1"),
    ("train.target_accuracy=0", r"train.target_accuracy=0 must be in \(0, 1\] or null"),
    ("train.target_accuracy=1.5", r"train.target_accuracy=1.5 must be in \(0, 1\] or null"),
    ("train.batch_size=0", r"train.batch_size=0 must be an integer >= 1"),
    ("train.batch_size=abc", r"train.batch_size=abc must be an integer >= 1"),
    ("train.eval_batch_size=-16", r"train.eval_batch_size=-16 must be an integer >= 1"),
    ("optim.weight_decay=-0.1", r"optim.weight_decay=-0.1 must be a number >= 0"),
    ("optim.b1=1", r"optim.b1=1 must be in \[0, 1\)"),
    ("optim.b2=-0.5", r"optim.b2=-0.5 must be in \[0, 1\)"),
    ("optim.warmup_epochs=-1", r"optim.warmup_epochs=-1 must be a number >= 0"),
    ("+optim.momentum=-0.9", r"optim.momentum=-0.9 must be a number >= 0"),
    ("+optim.lr=0.1", r"unknown key optim.lr \(known: "),
    ("+train.epoch=3", r"unknown key train.epoch \(known: "),
])
def test_bad_training_settings_are_named_before_anything_is_written(smoke_run, tmp_path,
                                                                    override, message):
    config = smoke_config(smoke_run, override)
    with pytest.raises(InputError, match=f"^{message}"):
        training.prepare(config, tmp_path / "run")
    with pytest.raises(InputError, match=f"^{message}"):
        train_and_evaluate(config, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_a_cached_dataset_is_made_again_when_the_generator_changes(tmp_path, monkeypatch):
    config = smoke_config(tmp_path, "splits.train=8", "splits.val=4", "splits.test=4")
    _, first, _ = training.load_data(config)
    assert training.load_data(config)[1] == first  # read back, not made again
    monkeypatch.setattr(training, "generator_source", lambda: "the generator, edited")
    _, second, _ = training.load_data(config)
    assert second != first and (second / "dataset.yaml").is_file()
