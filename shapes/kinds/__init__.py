"""The registry of shape kinds: the four primitive classes and the negative families.

A primitive kind (`shapes.kinds.base.Kind`) owns everything that differs between primitives: its
mesh, random dimensions and resting pose, surface distance, first guess and free sizes for fitting,
the terms its fit is published in, and where a parallel-jaw gripper may hold it. Its label is its
place in `KINDS`. Adding one is a module here, its entry below and its weight in
`configs/proportions/`.

A negative family (`shapes.kinds.negatives.NegativeKind`) is a kind of shape that is none of the
four, labelled `other` (label 4, after the four, in datasets that have it). Adding one is a class
in `shapes.kinds.negatives` and its entry in `FAMILIES` there.
"""

from shapes.errors import lookup
from shapes.kinds.base import Kind, ShapeKind
from shapes.kinds.cone import Cone
from shapes.kinds.cube import Cube
from shapes.kinds.cylinder import Cylinder
from shapes.kinds.negatives import DEFAULT_NEGATIVES, FAMILIES, OTHER, NegativeKind
from shapes.kinds.sphere import Sphere

KINDS: dict[str, Kind] = {kind.name: kind for kind in (Cube(), Cylinder(), Cone(), Sphere())}
CLASSES: tuple[str, ...] = tuple(KINDS)
# The classes of a dataset with negatives: `other` comes after the four.
OPEN_SET_CLASSES: tuple[str, ...] = (*CLASSES, OTHER)
NEGATIVES: dict[str, NegativeKind] = {family.name: family() for family in FAMILIES}
# What an object of no known class is gripped as: its bounding box (the thesis' recovery).
RECOVERY_KIND = "cube"

__all__ = ["CLASSES", "DEFAULT_NEGATIVES", "KINDS", "NEGATIVES", "OPEN_SET_CLASSES", "OTHER",
           "RECOVERY_KIND", "Kind", "NegativeKind", "ShapeKind", "get_kind", "get_negative"]


def get_kind(name: str) -> Kind:
    """The primitive kind called `name`."""
    return lookup(KINDS, name, "class")


def get_negative(name: str) -> NegativeKind:
    """The negative family called `name`."""
    return lookup(NEGATIVES, name, "negative family")
