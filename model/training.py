"""Training and evaluation of a classifier: `train_and_evaluate(config, workdir)`.

Adam (optax) on softmax cross-entropy, as in the thesis; batches split over all local devices;
validation every epoch, the best and the last state checkpointed; the test split scored with the
best. `workdir` receives checkpoints/, tb/ (TensorBoard) and metrics.json.
"""

import hashlib
import json
import math
import shutil
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import jax
import numpy as np
import optax
import yaml
from flax import nnx
from jax.sharding import NamedSharding, PartitionSpec

from model import build_model, point_count, symmetry
from model import checkpoint as ckpt
from model.figures import confusion_figure
from model.inference import predict, versions
from model.metrics import score
from shapes import CLASSES, InputError
from shapes.atomic import held_alone, replace_folder, write_json
from shapes.dataset import (
    SPLITS,
    DatasetSpec,
    generator_source,
    load_points,
    load_split,
    write_dataset,
)
from shapes.kinds import OPEN_SET_CLASSES
from shapes.pointsets import split_point_sets
from shapes.voxelize import VoxelSpec

DEFAULT_TARGET = 0.85
OPTIMIZERS = ("adam", "adamw", "sgd")
SCHEDULES = ("constant", "cosine", "warmup_cosine")
TRAIN_KEYS = ("epochs", "batch_size", "eval_batch_size", "target_accuracy", "resume", "export",
              "log_every", "augment")
OPTIM_KEYS = ("name", "learning_rate", "b1", "b2", "weight_decay", "schedule", "warmup_epochs",
              "momentum")
# What a numeric setting must be: a test of its value and the words for it.
WHOLE = (lambda v: v >= 1 and v.is_integer(), "an integer >= 1")
TRAIN_BOUNDS = {"epochs": WHOLE, "log_every": WHOLE, "batch_size": WHOLE, "eval_batch_size": WHOLE,
                "target_accuracy": (lambda v: 0 < v <= 1, "in (0, 1] or null")}
OPTIM_BOUNDS = {"learning_rate": (lambda v: v > 0, "a number > 0"),
                "weight_decay": (lambda v: v >= 0, "a number >= 0"),
                "b1": (lambda v: 0 <= v < 1, "in [0, 1)"),
                "b2": (lambda v: 0 <= v < 1, "in [0, 1)"),
                "warmup_epochs": (lambda v: v >= 0, "a number >= 0"),
                "momentum": (lambda v: v >= 0, "a number >= 0")}
EPOCH_TAGS = {"train_loss": "train/loss_epoch", "train_accuracy": "train/accuracy_epoch",
              "val_loss": "val/loss", "val_accuracy": "val/accuracy"}


def load_data(config: Mapping) -> tuple[dict, Path, tuple[str, ...]]:
    """{split: (inputs, labels)} from config.data.dir, or from the dataset the config describes
    (generated once into config.data.cache, keyed by its content and the generator's code), its
    folder and class names: the four primitives, and `other` when the dataset has negative
    shapes. The inputs are occupancy grids, or point sets (shapes.pointsets) for a model that
    reads points."""
    data, count = config["data"], point_count(config["model"])
    if data.get("dir"):
        folder = Path(data["dir"])
    else:
        spec = DatasetSpec.from_config(config)
        key = hashlib.sha256((yaml.safe_dump(spec.to_config()) + generator_source()).encode()
                             ).hexdigest()[:16]
        # Point models get a folder of their own (with voxels too), so a sweep's jobs never
        # rewrite a folder another job reads.
        folder = Path(data["cache"]) / (f"{key}-points" if count else key)
        if not (folder / "dataset.yaml").is_file():
            print(f"generating the dataset into {folder}", flush=True)
            write_dataset(spec, folder, "both" if count else "voxels",
                          workers=data.get("workers", 0))
    splits, names = {}, set()
    for split in SPLITS:
        inputs, labels, classes = (load_point_sets(folder, split, count) if count
                                   else load_split(folder, split))
        if classes not in (CLASSES, OPEN_SET_CLASSES):
            raise InputError(f"{folder}/{split}.npz: classes {classes} are neither {CLASSES} "
                             f"nor {OPEN_SET_CLASSES}")
        splits[split] = (inputs, labels)
        names.add(classes)
    sizes = {v.shape[1] for v, _ in splits.values()}
    if len(sizes) != 1:
        raise InputError(f"{folder}: the splits have different grid sizes {sorted(sizes)}")
    if len(names) != 1:
        raise InputError(f"{folder}: the splits have different classes {sorted(names)}")
    return splits, folder, names.pop()


def load_point_sets(folder: Path, split: str, count: int):
    """The point sets (N x count x 3), labels and class names of a split written with points,
    normalised by the dataset's voxelizer settings; set i of split k is drawn seeded by (k, i)."""
    points, offsets, labels, classes = load_points(folder, split)
    voxel = VoxelSpec(**yaml.safe_load((folder / "dataset.yaml").read_text())["voxel"])
    return split_point_sets(points, offsets, count, voxel, SPLITS.index(split)), labels, classes


def input_record(count: int | None, voxel: Mapping) -> dict:
    """What a checkpoint's model reads: occupancy grids, or `count` points per shape normalised
    as the voxelizer `voxel` grids them (shapes.pointsets)."""
    if count is None:
        return {"kind": "grids"}
    return {"kind": "points", "points": count, "normalisation": dict(voxel),
            "units": "half the grid's side, about the grid's centre"}


def make_optimizer(config: Mapping, total_steps: int, steps_per_epoch: int):
    """An optax optimizer and its learning-rate schedule from the `optim` config."""
    name, schedule_name = config.get("name"), config.get("schedule", "constant")
    if name not in OPTIMIZERS:
        raise InputError(f"unknown optimizer {name!r} (known: {', '.join(OPTIMIZERS)})")
    if schedule_name not in SCHEDULES:
        raise InputError(f"unknown schedule {schedule_name!r} (known: {', '.join(SCHEDULES)})")
    check_settings("optim", config, OPTIM_KEYS, OPTIM_BOUNDS)
    rate = float(config["learning_rate"])
    if schedule_name == "constant":
        schedule = optax.constant_schedule(rate)
    elif schedule_name == "cosine":
        schedule = optax.cosine_decay_schedule(rate, max(total_steps, 1))
    else:
        warmup = int(config.get("warmup_epochs", 1) * steps_per_epoch)
        schedule = optax.warmup_cosine_decay_schedule(0.0, rate, max(warmup, 1),
                                                      max(total_steps, warmup + 1))
    decay = float(config.get("weight_decay", 0.0))
    if name == "adam":
        tx = optax.adam(schedule, b1=config.get("b1", 0.9), b2=config.get("b2", 0.999))
        if decay:
            tx = optax.chain(optax.add_decayed_weights(decay), tx)
    elif name == "adamw":
        tx = optax.adamw(schedule, b1=config.get("b1", 0.9), b2=config.get("b2", 0.999),
                         weight_decay=decay)
    else:
        tx = optax.chain(optax.add_decayed_weights(decay),
                         optax.sgd(schedule, momentum=config.get("momentum", 0.9)))
    return tx, schedule


def check_settings(section: str, config: Mapping, known: tuple, bounds: Mapping,
                   nullable: tuple = ()) -> None:
    """An InputError for a key of `config` not in `known`, or a numeric setting out of its
    `bounds` (null only for the keys in `nullable`)."""
    for key in config:
        if key not in known:
            raise InputError(f"unknown key {section}.{key} (known: {', '.join(known)})")
    for key, (test, words) in bounds.items():
        if key not in config or (config[key] is None and key in nullable):
            continue
        try:
            value = float(config[key])
        except (TypeError, ValueError):
            value = math.nan
        if not (math.isfinite(value) and test(value)):
            raise InputError(f"{section}.{key}={config[key]} must be {words}")


def augment(inputs: np.ndarray, rng: np.random.Generator, flip: bool, rotate: bool) -> np.ndarray:
    """A random one of model.symmetry's label-keeping symmetries for each of a batch of grids or
    point sets: quarter turns about "up" (z), mirror images, or both."""
    out = inputs
    if rotate:
        out = symmetry.turn(out, rng.integers(0, symmetry.TURNS, len(inputs)))
    if flip:
        out = symmetry.mirror(out, rng.random(len(inputs)) < 0.5)
    return np.ascontiguousarray(out)


def loss_fn(model, voxels, labels):
    logits = model(voxels)
    loss = optax.softmax_cross_entropy_with_integer_labels(logits, labels).mean()
    return loss, logits


@nnx.jit
def train_step(model, optimizer, voxels, labels):
    (loss, logits), grads = nnx.value_and_grad(loss_fn, has_aux=True)(model, voxels, labels)
    optimizer.update(model, grads)
    return loss, (logits.argmax(-1) == labels).mean()


@dataclass
class Run:
    """What one training run holds between epochs."""

    config: Mapping
    workdir: Path
    splits: dict
    model: nnx.Module
    optimizer: nnx.Optimizer
    schedule: Callable
    sharding: NamedSharding
    record: dict
    history: list = field(default_factory=list)
    step: int = 0
    best: float = -1.0
    train_time: float = 0.0
    train_samples: int = 0

    @property
    def last_dir(self) -> Path:
        return self.workdir / "checkpoints" / "last"

    @property
    def best_dir(self) -> Path:
        return self.workdir / "checkpoints" / "best"


def train_and_evaluate(config: Mapping, workdir) -> dict:
    """Train the configured model, score the best state on the test split; returns the metrics."""
    from tensorboardX import SummaryWriter

    finished = Path(workdir) / "metrics.json"
    if config["train"].get("resume") == "auto" and finished.is_file():
        check_run_settings(config)  # kept as it is, it still names a bad setting
        _check_saved_model(config, Path(workdir) / "checkpoints" / "best")
        print(f"{workdir} finished earlier: its metrics.json is kept", flush=True)
        return json.loads(finished.read_text())
    run = prepare(config, Path(workdir))
    with held_alone(run.workdir, "training"):
        return _train(run, config, SummaryWriter(str(run.workdir / "tb")))


def _train(run: Run, config: Mapping, writer) -> dict:
    """The epochs of a prepared run, its best state scored on the test split, its metrics
    written (and exported)."""
    train_cfg = config["train"]
    target = train_cfg.get("target_accuracy")
    print(f"seed {config['seed']}; {len(jax.local_devices())} device(s); "
          f"versions {versions()}", flush=True)
    started = time.perf_counter() - (run.history[-1]["elapsed_s"] if run.history else 0.0)
    try:
        for epoch in range(len(run.history), int(train_cfg["epochs"])):
            if target is not None and run.history and run.history[-1]["val_accuracy"] >= target:
                break
            train_epoch(run, epoch, writer, started)
        best_state, _ = ckpt.restore(run.best_dir, {"model": ckpt.abstract_state(run.model)})
        nnx.update(run.model, best_state["model"])
        test_x, test_y = run.splits["test"]
        test = score(predict(run.model, test_x, int(train_cfg["eval_batch_size"]), run.sharding),
                     test_y)
        goal = DEFAULT_TARGET if target is None else target
        reached = [h["elapsed_s"] for h in run.history if h["val_accuracy"] >= goal]
        metrics = {
            "val_accuracy": run.best, "test_accuracy": test["accuracy"],
            "test_loss": test["loss"], "epochs": len(run.history), "steps": run.step,
            "wall_s": round(time.perf_counter() - started, 3),
            "train_samples_per_s": (round(run.train_samples / run.train_time, 2)
                                    if run.train_time else None),
            "time_to_target_s": reached[0] if reached else None, "target_accuracy": goal,
            "confusion": test["confusion"], "classes": run.record["classes"],
            "seed": config["seed"], "versions": versions(), "history": run.history,
        }
        _log_final(writer, config, metrics)
    finally:
        writer.close()
    write_json(run.workdir / "metrics.json", metrics)
    if train_cfg.get("export"):
        export(run.best_dir, run.workdir / "metrics.json", Path(train_cfg["export"]))
    return metrics


def check_run_settings(config: Mapping) -> None:
    """The `train` and `optim` settings: a bad name or value fails before any work."""
    train_cfg = config["train"]
    check_settings("train", train_cfg, TRAIN_KEYS, TRAIN_BOUNDS, nullable=("target_accuracy",))
    make_optimizer(config["optim"], 1, 1)
    if train_cfg.get("resume") not in (True, False, None, "auto"):
        raise InputError(f"train.resume={train_cfg.get('resume')} must be true, false or auto")


def prepare(config: Mapping, workdir: Path) -> Run:
    """Check the config, load the data, build model and optimizer, restore them on resume.

    Everything that can be wrong with the input fails here, before the run folder is written.
    """
    train_cfg = config["train"]
    last_dir = workdir / "checkpoints" / "last"
    check_run_settings(config)
    devices = jax.local_devices()
    for name in ("batch_size", "eval_batch_size"):
        size = int(train_cfg[name])
        if size <= 0 or size % len(devices):
            raise InputError(f"train.{name}={size} must be a positive multiple of the "
                             f"{len(devices)} devices")
    resume = train_cfg.get("resume")
    if resume == "auto":
        resume = ckpt.latest_step(last_dir) is not None
    elif resume and ckpt.latest_step(last_dir) is None:
        raise InputError(f"train.resume: no checkpoint in {last_dir}")
    splits, data_folder, classes = load_data(config)
    train_x = splits["train"][0]
    batch_size = int(train_cfg["batch_size"])
    steps_per_epoch = len(train_x) // batch_size
    if steps_per_epoch == 0:
        raise InputError(f"train.batch_size={batch_size} is larger than the training split "
                         f"({len(train_x)})")
    seed, model_cfg = int(config["seed"]), dict(config["model"])
    dataset = yaml.safe_load((data_folder / "dataset.yaml").read_text())
    count = point_count(model_cfg)
    grid = dataset["voxel"]["size"] if count else train_x.shape[1]
    model = build_model(model_cfg, grid=grid, num_classes=len(classes),
                        rngs=nnx.Rngs(params=seed, dropout=seed + 1),
                        conv=config.get("conv", "auto"))
    tx, schedule = make_optimizer(config["optim"], int(train_cfg["epochs"]) * steps_per_epoch,
                                  steps_per_epoch)
    optimizer = nnx.Optimizer(model, tx, wrt=nnx.Param)
    mesh = jax.make_mesh((len(devices),), ("batch",), devices=devices,
                         axis_types=(jax.sharding.AxisType.Auto,))
    nnx.update((model, optimizer), jax.device_put(nnx.state((model, optimizer)),
                                                  NamedSharding(mesh, PartitionSpec())))
    record = {"model": model_cfg, "grid": grid, "classes": list(classes), "seed": seed,
              "optim": dict(config["optim"]), "data": str(data_folder), "dataset": dataset,
              "input": input_record(count, dataset["voxel"])}
    run = Run(config, workdir, splits, model, optimizer, schedule,
              NamedSharding(mesh, PartitionSpec("batch")), record)
    if resume:
        _check_saved_model(config, last_dir, grid)
        state, saved = ckpt.restore(last_dir, {"model": ckpt.abstract_state(model),
                                               "optimizer": ckpt.abstract_state(optimizer)})
        nnx.update(model, state["model"])
        nnx.update(optimizer, state["optimizer"])
        run.history, run.step = saved["history"], saved["step"]
        run.best = max(h["val_accuracy"] for h in run.history)
        print(f"resuming {workdir} after epoch {len(run.history)}", flush=True)
    return run


def _check_saved_model(config: Mapping, folder: Path, grid: int | None = None) -> None:
    """An InputError unless the checkpoint in `folder` holds the model the config asks for."""
    saved = ckpt.read_record(folder)
    if saved["model"] != dict(config["model"]) or grid not in (None, saved["grid"]):
        raise InputError(f"train.resume: {folder} holds model {saved['model']}, "
                         f"the config asks for {dict(config['model'])}")


def train_epoch(run: Run, epoch: int, writer, started: float) -> None:
    """One pass over the training split, then validation and checkpoints."""
    from tqdm import tqdm

    train_cfg = run.config["train"]
    (train_x, train_y), (val_x, val_y) = run.splits["train"], run.splits["val"]
    batch_size = int(train_cfg["batch_size"])
    steps = len(train_x) // batch_size
    # Shuffling and augmentation depend on (seed, epoch) alone, so a resumed run sees the same.
    rng = np.random.default_rng([int(run.config["seed"]), epoch])
    order = rng.permutation(len(train_x))[:steps * batch_size]
    run.model.train()
    bar = tqdm(range(steps), desc=f"epoch {epoch + 1}/{train_cfg['epochs']}", leave=False,
               disable=not sys.stderr.isatty())
    losses, accuracies = [], []
    for i in bar:
        index = np.sort(order[i * batch_size:(i + 1) * batch_size])
        voxels = augment(train_x[index], rng, **train_cfg["augment"])
        tick = time.perf_counter()
        loss, accuracy = train_step(run.model, run.optimizer,
                                    jax.device_put(voxels, run.sharding),
                                    jax.device_put(train_y[index], run.sharding))
        loss, accuracy = float(loss), float(accuracy)
        if not math.isfinite(loss):  # stop before the diverged state is checkpointed
            raise InputError(f"training loss is {loss} at epoch {epoch + 1} step {run.step}")
        if run.step > 0:  # the first step compiles
            run.train_time += time.perf_counter() - tick
            run.train_samples += batch_size
        losses.append(loss)
        accuracies.append(accuracy)
        if run.step % int(train_cfg["log_every"]) == 0:
            writer.add_scalar("train/loss", loss, run.step)
            writer.add_scalar("train/accuracy", accuracy, run.step)
            writer.add_scalar("train/learning_rate", float(run.schedule(run.step)), run.step)
        bar.set_postfix(loss=f"{loss:.3f}", acc=f"{accuracy:.3f}")
        run.step += 1
    val = score(predict(run.model, val_x, int(train_cfg["eval_batch_size"]), run.sharding), val_y)
    entry = {"epoch": epoch + 1, "step": run.step, "train_loss": float(np.mean(losses)),
             "train_accuracy": float(np.mean(accuracies)), "val_loss": val["loss"],
             "val_accuracy": val["accuracy"], "elapsed_s": round(time.perf_counter() - started, 3)}
    run.history.append(entry)
    for name, tag in EPOCH_TAGS.items():
        writer.add_scalar(tag, entry[name], epoch + 1)
    print(f"epoch {epoch + 1}/{train_cfg['epochs']}  loss {entry['train_loss']:.4f}  "
          f"train {entry['train_accuracy']:.4f}  val {entry['val_accuracy']:.4f}  "
          f"({entry['elapsed_s']:.0f} s)", flush=True)
    record = run.record | {"history": run.history, "step": run.step}
    if val["accuracy"] > run.best:
        run.best = val["accuracy"]
        ckpt.save(run.best_dir, run.step, {"model": nnx.state(run.model)}, record)
    ckpt.save(run.last_dir, run.step, {"model": nnx.state(run.model),
                                       "optimizer": nnx.state(run.optimizer)}, record)


def export(checkpoint_dir: Path, metrics_file: Path, target: Path) -> None:
    """Copy a best checkpoint and its metrics to `target`, replacing it whole or not at all."""
    staging = target.with_name(f".{target.name}.new")
    shutil.rmtree(staging, ignore_errors=True)
    shutil.copytree(checkpoint_dir, staging)
    shutil.copy2(metrics_file, staging / "metrics.json")
    replace_folder(staging, target)
    print(f"exported the best checkpoint to {target}", flush=True)


def _log_final(writer, config, metrics):
    from tensorboardX.summary import hparams

    figure = confusion_figure(metrics["confusion"], "test", metrics["classes"])
    writer.add_figure("test/confusion", figure, metrics["steps"])  # add_figure closes it
    flat = {"model": config["model"]["name"], "optim": config["optim"]["name"],
            "learning_rate": float(config["optim"]["learning_rate"]),
            "batch_size": int(config["train"]["batch_size"]), "seed": int(config["seed"])}
    flat |= {f"proportions/{k}": float(v) for k, v in config.get("proportions", {}).items()}
    final = {"hparams/val_accuracy": metrics["val_accuracy"],
             "hparams/test_accuracy": metrics["test_accuracy"]}
    for summary in hparams(flat, final):
        writer.file_writer.add_summary(summary)
    for name, value in final.items():
        writer.add_scalar(name, value, metrics["steps"])
