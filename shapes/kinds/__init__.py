"""The registry of shape kinds: one module per kind, its label its place in `KINDS`.

A kind (`shapes.kinds.base.Kind`) owns everything that differs between shapes: its mesh, random
dimensions and resting pose, surface distance, first guess and free sizes for fitting, the terms
its fit is published in, and where a parallel-jaw gripper may hold it. Adding a kind is one
module here, its entry below and its weight in `configs/proportions/`.
"""

from shapes.errors import InputError
from shapes.kinds.base import Kind
from shapes.kinds.cone import Cone
from shapes.kinds.cube import Cube
from shapes.kinds.cylinder import Cylinder
from shapes.kinds.sphere import Sphere

KINDS: dict[str, Kind] = {kind.name: kind for kind in (Cube(), Cylinder(), Cone(), Sphere())}
CLASSES: tuple[str, ...] = tuple(KINDS)
# What an object of no known class is gripped as: its bounding box (the thesis' recovery).
RECOVERY_KIND = "cube"


def get_kind(name: str) -> Kind:
    """The kind called `name`."""
    try:
        return KINDS[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown class {name!r} (known: {', '.join(CLASSES)})") from None
