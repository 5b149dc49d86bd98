"""Checkpoints of a classifier: its state (Orbax) and a JSON record of what it is.

A checkpoint folder holds Orbax steps of {"model": ..., "optimizer": ...} (the optimizer only
where training resumes from it); the record names the model and its hyper-parameters, the
grid size and class names, so `load_classifier` can rebuild the network alone. `default` names
the pretrained checkpoint shipped with the package.

Each step also holds the sha256 of its state and record files (`checksums.json`), checked before
anything is restored: a file damaged after its save is named instead of being read. Steps saved
before checksums were recorded are restored unchecked.

An ensemble's folder holds `ensemble.json` instead, listing its members' checkpoint folders
(relative to it; model.ensemble makes one): `load_members` loads them all, and
`model.inference.Classifier` averages their probabilities. It may also name a `gate`: a net
trained with the negative class `other` beside the four, which decides nothing of the class and
gives the ensemble its open-set score `not_other` (model.openset).

Any checkpoint folder may hold `calibration.json` beside it: the temperature fitted on its
recipe's validation split (model.inference.calibrate), which `Classifier` applies unless told
another. model.ensemble writes one for every ensemble, whose mean probabilities are less sure
than any member's.
"""

import hashlib
import json
import logging
from pathlib import Path

import jax
import orbax.checkpoint as ocp
from flax import nnx

from shapes import InputError
from shapes.atomic import atomic_path

PRETRAINED = Path(__file__).parent / "pretrained"
CHECKSUMS = "checksums.json"
ITEMS = ("state", "record")  # the folders of a step that Orbax restores from
ENSEMBLE_FILE = "ensemble.json"
CALIBRATION_FILE = "calibration.json"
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
    step_dir = Path(folder) / str(step)
    with atomic_path(step_dir / CHECKSUMS) as tmp:
        tmp.write_text(json.dumps(_checksums(step_dir), indent=1))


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
    return _restore(folder, record=ocp.args.JsonRestore())["record"]


def restore(folder, abstract_state) -> tuple[object, dict]:
    """The state saved in `folder`, shaped like `abstract_state`, and its record."""
    restored = _restore(folder, state=ocp.args.StandardRestore(abstract_state),
                        record=ocp.args.JsonRestore())
    return restored["state"], restored["record"]


def resolve(checkpoint) -> Path:
    """A checkpoint folder from a name: `default`, a run folder (its best checkpoint), a path, or
    an ensemble's folder."""
    path = PRETRAINED / "default" if str(checkpoint) == "default" else Path(checkpoint)
    if (path / "checkpoints" / "best").is_dir():
        path = path / "checkpoints" / "best"
    if is_ensemble(path):
        return path
    if latest_step(path) is None:
        raise InputError(f"no checkpoint in {path}")
    return path


def is_ensemble(folder: Path) -> bool:
    return (folder / ENSEMBLE_FILE).is_file()


def member_folders(checkpoint) -> list[Path]:
    """The checkpoint folders a name stands for: its own, or the members its ensemble lists."""
    folder = resolve(checkpoint)
    if not is_ensemble(folder):
        return [folder]
    listing, entries = _ensemble_listing(folder)
    members = entries.get("members")
    if (not isinstance(members, list) or not members
            or not all(isinstance(member, str) for member in members)):
        raise InputError(f"{listing}: `members` must be a non-empty list of folders")
    return [_listed_net(listing, folder / member) for member in members]


def gate_folder(checkpoint) -> Path | None:
    """The checkpoint folder of an ensemble's gate, or None where it names none (one net has
    none)."""
    folder = resolve(checkpoint)
    if not is_ensemble(folder):
        return None
    listing, entries = _ensemble_listing(folder)
    gate = entries.get("gate")
    if gate is None:
        return None
    if not isinstance(gate, str):
        raise InputError(f"{listing}: `gate` must be a folder, got {gate!r}")
    return _listed_net(listing, folder / gate)


def _ensemble_listing(folder: Path) -> tuple[Path, dict]:
    listing = folder / ENSEMBLE_FILE
    try:
        entries = json.loads(listing.read_text())
    except (OSError, ValueError) as error:
        raise InputError(f"{listing}: unreadable ensemble ({type(error).__name__}: {error})"
                         ) from None
    if not isinstance(entries, dict):
        raise InputError(f"{listing}: an ensemble lists its `members` in an object")
    return listing, entries


def _listed_net(listing: Path, path: Path) -> Path:
    """A checkpoint folder an ensemble lists, which must be one net."""
    folder = resolve(path)
    if is_ensemble(folder):
        raise InputError(f"{listing}: its member {folder} is an ensemble itself")
    return folder


def stored_temperature(checkpoint) -> float:
    """The temperature in the `calibration.json` of a checkpoint's folder; 1 where it has none."""
    listing = resolve(checkpoint) / CALIBRATION_FILE
    if not listing.is_file():
        return 1.0
    try:
        return positive_temperature(json.loads(listing.read_text())["temperature"])
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise InputError(f"{listing}: unreadable calibration ({type(error).__name__}: {error})"
                         ) from None
    except InputError as error:
        raise InputError(f"{listing}: {error}") from None


def positive_temperature(value) -> float:
    """`value` as a temperature: a finite positive number, or an InputError saying so."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            0 < value < float("inf")):
        raise InputError(f"temperature must be a positive number, got {value!r}")
    return float(value)


def load_members(checkpoint="default", conv: str = "auto") -> list[tuple[nnx.Module, dict]]:
    """The trained model and record of each checkpoint a name stands for (one, or an
    ensemble's members)."""
    return [_load(folder, conv) for folder in member_folders(checkpoint)]


def load_classifier(checkpoint="default", conv: str = "auto") -> tuple[nnx.Module, dict]:
    """The trained model of a checkpoint (in eval mode) and its record."""
    folder = resolve(checkpoint)
    if is_ensemble(folder):
        raise InputError(f"{folder} is an ensemble: read it with model.inference.Classifier")
    return _load(folder, conv)


def _load(folder: Path, conv: str) -> tuple[nnx.Module, dict]:
    from model import build_model

    record = read_record(folder)
    # Shapes only: initializing weights that the checkpoint replaces costs a compile per layer.
    graphdef, shapes = nnx.split(nnx.eval_shape(lambda: build_model(
        record["model"], grid=record["grid"], num_classes=len(record["classes"]),
        rngs=nnx.Rngs(0), conv=conv)))
    state, record = restore(folder, {"model": abstract_state(shapes)})
    model = nnx.merge(graphdef, state["model"])
    model.eval()
    return model, record


def _restore(folder, **items) -> dict:
    """The latest step of `folder`, its checksums checked; any failure is one InputError line."""
    step = latest_step(folder)
    if step is None:
        raise InputError(f"no checkpoint in {folder}")
    _verify(Path(folder) / str(step))
    try:
        with manager(folder, create=False) as checkpoints:
            return checkpoints.restore(step, args=ocp.args.Composite(**items))
    except Exception as error:  # Orbax and TensorStore raise many kinds, in long chains
        while error.__cause__ is not None:
            error = error.__cause__
        cause = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise InputError(f"{folder}: cannot restore step {step}: {cause}") from None


def _checksums(step_dir: Path) -> dict:
    return {str(path.relative_to(step_dir)): _sha256(path)
            for item in ITEMS for path in sorted((step_dir / item).rglob("*")) if path.is_file()}


def _verify(step_dir: Path) -> None:
    listing = step_dir / CHECKSUMS
    if not listing.is_file():
        return
    try:
        recorded = json.loads(listing.read_text())
    except (OSError, ValueError) as error:
        raise InputError(f"{listing}: unreadable checksums ({error})") from None
    for name, digest in recorded.items():
        path = step_dir / name
        if not path.is_file():
            raise InputError(f"{path} is missing: the checkpoint {step_dir} is incomplete")
        if _sha256(path) != digest:
            raise InputError(f"{path} does not match its checksum: the checkpoint {step_dir} "
                             "is damaged")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as file:
        while chunk := file.read(1 << 20):
            digest.update(chunk)
    return digest.hexdigest()
