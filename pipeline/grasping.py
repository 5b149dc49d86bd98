"""Grasping points on a fitted primitive, scored for a parallel-jaw gripper.

Candidates follow the thesis (3.2.5), each kind giving its own (`Kind.contact_pairs`): a box or
cylinder is gripped across a pair of opposite faces of its axis-aligned box (the pair along "up"
is dropped: the jaws would press on the support), a cone across its base, a sphere across a
horizontal diameter; no pair closes within 30 degrees of "up" while another is left. Each pair
slides over its faces (a box's) or along the axis (a cylinder's) until its line passes as near
the centre of mass as the faces allow: an object of
several parts is held through the centre of the whole, not of the part fitted. A pair scores by
how antipodal it is (the angle between the grasp line and each contact normal against the
friction cone, as in Nguyen 1988 and Dex-Net), whether it fits the gripper's opening, and how far
the grasp line passes from the centre of mass. The gripper comes in from above: its approach
direction is the one across the grasp line nearest to straight down (`approach_direction`).
"""

from dataclasses import dataclass

import numpy as np

from pipeline import checks
from shapes.kinds.base import ContactPair
from shapes.primitives import Primitive

MAX_TILT_DEG = 30.0


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper: opening range, square finger pads, how far the fingers reach below
    the palm and how thick they are (metres), and the contact friction coefficient."""

    min_width: float = 0.005
    max_width: float = 0.15
    friction: float = 0.5
    pad_size: float = 0.02
    finger_length: float = 0.1
    finger_thickness: float = 0.01

    def __post_init__(self):
        checks.positive("min_width", self.min_width)
        checks.number("max_width", self.max_width)
        checks.ordered("min_width", self.min_width, "max_width", self.max_width)
        checks.positive("friction", self.friction)
        for name in ("pad_size", "finger_length", "finger_thickness"):
            checks.positive(name, getattr(self, name))
        checks.ordered("pad_size", self.pad_size, "finger_length", self.finger_length)


@dataclass(frozen=True)
class Grasp:
    points: np.ndarray  # 2 x 3
    normals: np.ndarray  # outward surface normals at the two contacts, 2 x 3
    width: float
    score: float
    approach: np.ndarray  # unit vector the gripper moves along to reach the contacts


def approach_direction(points: np.ndarray, up) -> np.ndarray:
    """The unit vector across the grasp line (points[0] -> points[1]) nearest to -up: the jaws come
    down over the object. A vertical grasp line (no such vector) is approached horizontally."""
    line = points[1] - points[0]
    line = line / np.linalg.norm(line)
    down = -np.asarray(up, float) / np.linalg.norm(up)
    across = down - (down @ line) * line
    if np.linalg.norm(across) < 1e-6:
        helper = np.array([1.0, 0.0, 0.0]) if abs(line[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        across = np.cross(line, helper)
    return across / np.linalg.norm(across)


def candidates(primitive: Primitive, up: np.ndarray, mass_centre=None) -> list[ContactPair]:
    """(contacts 2 x 3, outward normals 2 x 3) pairs for the primitive's kind, slid toward
    `mass_centre` (default: the primitive's centre)."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    half = primitive.dims / 2
    # The mass centre in the primitive's frame, held within its extent.
    toward = np.clip(primitive.to_local(np.asarray(
        primitive.translation if mass_centre is None else mass_centre, float)[None])[0],
        -half, half)
    pairs = primitive.shape.contact_pairs(primitive, toward, up)
    # Jaws closing within MAX_TILT_DEG of "up" would press on the support: keep the others, or
    # the least steep pair when none is left.
    steepness = [abs(normals[0] @ up) for _, normals in pairs]
    level = [pair for pair, s in zip(pairs, steepness, strict=True)
             if s < np.cos(np.radians(MAX_TILT_DEG))]
    return level or [pairs[int(np.argmin(steepness))]]


def score(points, normals, mass_centre, gripper: Gripper) -> float:
    """1 for an antipodal pair through the centre of mass that the gripper can open to; less
    as the contacts leave the friction cones or the line passes farther from the centre."""
    line = points[1] - points[0]
    width = float(np.linalg.norm(line))
    if width == 0 or not gripper.min_width <= width <= gripper.max_width:
        return 0.0
    direction = line / width
    cone = np.arctan(gripper.friction)
    # Each jaw pushes along the grasp line; the contact holds while that force lies in the cone
    # around the inward normal.
    angles = [np.arccos(np.clip(-(normals[0] @ direction), -1, 1)),
              np.arccos(np.clip(normals[1] @ direction, -1, 1))]
    antipodal = float(np.prod([max(0.0, 1 - a / cone) for a in angles]))
    offset = np.linalg.norm(np.cross(mass_centre - points[0], direction))
    return antipodal * float(np.exp(-offset / max(width, 1e-9)))


def best_grasp(primitive: Primitive, up, mass_centre, gripper: Gripper = Gripper()) -> Grasp | None:
    """The best-scoring candidate pair, or None when no pair scores above 0."""
    scored = [Grasp(p, n, float(np.linalg.norm(p[1] - p[0])), score(p, n, mass_centre, gripper),
                    approach_direction(p, up))
              for p, n in candidates(primitive, up, mass_centre)]
    scored = [g for g in scored if g.score > 0]
    return max(scored, key=lambda g: g.score) if scored else None
