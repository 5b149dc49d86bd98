"""Atomic file writes: a reader sees the old file or the complete new one, never a partial one;
and a folder held by one writer at a time (`held_alone`).

JSON is written strictly (`write_json`): NaN and infinities become null, which every parser reads.
"""

import contextlib
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from shapes.errors import InputError

LOCK = ".lock"


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside `path`; on success it replaces `path`, on error it is removed.

    The temporary name keeps the suffix (NumPy appends `.npz` to names without it) and starts with a
    dot, so globbing for `*.npz` never finds a half-written file.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    tmp = Path(tmp)
    os.chmod(tmp, 0o666 & ~_umask())
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def replace_folder(staging: str | os.PathLike, target: str | os.PathLike) -> None:
    """Put the finished folder `staging` in `target`'s place, replacing the folder there whole:
    two renames, so a reader finds the old folder or the new one (between the two, neither)."""
    staging, target = Path(staging), Path(target)
    previous = target.with_name(f".{target.name}.old")
    shutil.rmtree(previous, ignore_errors=True)
    if target.exists():
        os.replace(target, previous)
    os.replace(staging, target)
    shutil.rmtree(previous, ignore_errors=True)


@contextlib.contextmanager
def held_alone(folder: str | os.PathLike, what: str) -> Iterator[None]:
    """Hold `folder` for the block, or raise an InputError if another process holds it: two
    writers in one folder would interleave their files. The lock (flock on `folder`/.lock) goes
    with the process that holds it, however it ends."""
    import fcntl

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / LOCK, "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"{folder} is in use by another {what} (one per folder)") from None
        yield


def write_json(path: str | os.PathLike, value) -> None:
    """`value` as indented strict JSON, atomically; non-finite floats (NumPy's too) become null."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(strict_json(value), indent=2, allow_nan=False))


def strict_json(value):
    """Plain JSON values: NumPy scalars and arrays as Python ones, NaN and infinities as None."""
    if hasattr(value, "tolist"):  # NumPy scalars and arrays
        value = value.tolist()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: strict_json(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json(item) for item in value]
    return value


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
