"""Procedural partial-view primitives: shapes, a virtual depth scanner, the voxelizer, datasets.

Everything the classifier learns from, and the one voxelizer that the scene pipeline also calls on
real clusters. Labels follow `CLASSES` in this fixed order.
"""

CLASSES: tuple[str, ...] = ("cube", "cylinder", "cone", "sphere")


class InputError(ValueError):
    """Bad input or configuration; its message is one line that names the problem."""
