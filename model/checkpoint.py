"""Checkpoints of a classifier: its state (Orbax) and a JSON record of what it is.

A checkpoint folder holds Orbax steps of {"model": ..., "optimizer": ...} (the optimizer only
where training resumes from it); the record names the model and its hyper-parameters, the
grid size and class names, so `load_classifier` can rebuild the network alone. `default` names
the pretrained checkpoint shipped with the package.
"""

import logging
from pathlib import Path

import jax
import orbax.checkpoint as ocp
from flax import nnx

from shapes import InputError

PRETRAINED = Path(__file__).parent / "pretrained"
logging.getLogger("absl").setLevel(logging.WARNING)  # Orbax reports every save at INFO


def manager(folder, create: bool = True) -> ocp.CheckpointManager:
    """Keeps the newest step only; saves are atomic (Orbax commits a finished step by renaming).

    Opened to save (`create`), it first removes the unfinished steps of a process killed while
    saving."""
    options = ocp.CheckpointManagerOptions(max_to_keep=1, create=create,
                                           cleanup_tmp_directories=create,
                                           enable_async_checkpointing=False)
    return ocp.CheckpointManager(Path(folder).absolute(), options=options)


def save(folder, step: int, state, record: dict) -> None:
    """Save `step`, replacing a step of that number: a run resumed after a kill saves again what
    the killed process had saved (the same state, training being deterministic)."""
    with manager(folder) as checkpoints:
        if step in checkpoints.all_steps():
            checkpoints.delete(step)
        checkpoints.save(step, args=ocp.args.Composite(state=ocp.args.StandardSave(state),
                                                       record=ocp.args.JsonSave(record)),
                         force=True)


def abstract_state(tree):
    """Shapes and dtypes of an nnx object's state, to restore into."""
    return jax.tree.map(ocp.utils.to_shape_dtype_struct, nnx.state(tree))


def latest_step(folder) -> int | None:
    folder = Path(folder)
    if not folder.is_dir():
        return None
    with manager(folder, create=False) as checkpoints:
        return checkpoints.latest_step()


def read_record(folder) -> dict:
    step = _step_or_error(folder)
    with manager(folder, create=False) as checkpoints:
        return checkpoints.restore(step, args=ocp.args.Composite(
            record=ocp.args.JsonRestore()))["record"]


def restore(folder, abstract_state) -> tuple[object, dict]:
    """The state saved in `folder`, shaped like `abstract_state`, and its record."""
    step = _step_or_error(folder)
    with manager(folder, create=False) as checkpoints:
        restored = checkpoints.restore(step, args=ocp.args.Composite(
            state=ocp.args.StandardRestore(abstract_state), record=ocp.args.JsonRestore()))
    return restored["state"], restored["record"]


def resolve(checkpoint) -> Path:
    """A checkpoint folder from a name: `default`, a run folder (its best checkpoint) or a path."""
    path = PRETRAINED / "default" if str(checkpoint) == "default" else Path(checkpoint)
    if (path / "checkpoints" / "best").is_dir():
        path = path / "checkpoints" / "best"
    if latest_step(path) is None:
        raise InputError(f"no checkpoint in {path}")
    return path


def load_classifier(checkpoint="default", conv: str = "auto") -> tuple[nnx.Module, dict]:
    """The trained model of a checkpoint (in eval mode) and its record."""
    from model import build_model

    folder = resolve(checkpoint)
    record = read_record(folder)
    model = build_model(record["model"], grid=record["grid"], num_classes=len(record["classes"]),
                        rngs=nnx.Rngs(0), conv=conv)
    state, record = restore(folder, {"model": abstract_state(model)})
    nnx.update(model, state["model"])
    model.eval()
    return model, record


def _step_or_error(folder) -> int:
    step = latest_step(folder)
    if step is None:
        raise InputError(f"no checkpoint in {folder}")
    return step
