"""Procedural partial-view shapes: their kinds, a virtual depth scanner, the voxelizer, datasets.

Everything the classifier learns from, and the one voxelizer that the scene pipeline also calls on
real clusters. Labels follow `CLASSES`, the order of the kinds' registry (`shapes.kinds`).
"""

from shapes.errors import InputError, run_entry_point
from shapes.kinds import CLASSES

__all__ = ["CLASSES", "InputError", "run_entry_point"]
