"""Grasping points on a fitted primitive, scored for a parallel-jaw gripper.

Candidates follow the thesis (3.2.5), each kind giving its own (`Kind.contact_pairs`): a box or
cylinder is gripped across a pair of opposite faces of its axis-aligned box (the pair along "up"
is dropped: the jaws would press on the support), a cone across its flank, a sphere across a
horizontal diameter; no pair closes within 30 degrees of "up" while another is left. Each pair
slides over its faces (a box's) or along the axis (a cylinder's) until its line passes as near
the centre of mass as the faces allow: an object of
several parts is held through the centre of the whole, not of the part fitted. A pair scores by
how antipodal it is (the angle between the grasp line and each contact normal against the
friction cone, as in Nguyen 1988 and Dex-Net), whether it fits the gripper's opening, and how far
the grasp line passes from the centre of mass. The gripper comes in from above: its approach
direction is the one across the grasp line nearest to straight down (`approach_direction`).

`best_grasp` is the best of these pairs. `ranked_grasps` adds the fallbacks that the scan checks
(`pipeline.grasp_checks`) try when it fails: each pair slid over the surface in steps of half a
pad (`slides`; only shifts that keep both contacts on the primitive), approached from above or
level from either side (`approach_options`), and moved back along the approach until the palm
clears the primitive (`within_reach`: a tall box is held near its top); those whose pads would
touch the support the object rests on (the table, where the scene gives it) are left out
(`clears_support`); all scored, best first.
"""

from dataclasses import dataclass

import numpy as np

from pipeline import checks
from shapes.kinds.base import ContactPair
from shapes.primitives import Primitive

MAX_TILT_DEG = 30.0
SUPPORT_CLEARANCE = 0.003  # m between the pads and the support the object rests on


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper: opening range, square finger pads, how far the fingers reach below
    the palm and how thick they are, how thick the palm is (it spans the whole opening: the
    fingers ride along it) (metres), and the contact friction coefficient."""

    min_width: float = 0.005
    max_width: float = 0.15
    friction: float = 0.5
    pad_size: float = 0.02
    finger_length: float = 0.1
    finger_thickness: float = 0.01
    palm_thickness: float = 0.02

    def __post_init__(self):
        checks.positive("min_width", self.min_width)
        checks.number("max_width", self.max_width)
        checks.ordered("min_width", self.min_width, "max_width", self.max_width)
        checks.positive("friction", self.friction)
        for name in ("pad_size", "finger_length", "finger_thickness", "palm_thickness"):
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
    towards = mass_centre - points[0]
    offset = np.linalg.norm(towards - (towards @ direction) * direction)
    return antipodal * float(np.exp(-offset / max(width, 1e-9)))


def approach_options(points: np.ndarray, up) -> list[np.ndarray]:
    """From above (`approach_direction`) first, then level from either side of the grasp line
    (none for a vertical line)."""
    line = points[1] - points[0]
    level = np.cross(line / np.linalg.norm(line), np.asarray(up, float) / np.linalg.norm(up))
    above = [approach_direction(points, up)]
    if np.linalg.norm(level) < 1e-6:
        return above
    level /= np.linalg.norm(level)
    return [*above, level, -level]


def slides(primitive: Primitive, points: np.ndarray, up, step: float) -> list[np.ndarray]:
    """The pair shifted across its grasp line by multiples of `step` each way, along the approach
    from above, level across it or the primitive's axes across it, as far as the primitive
    reaches: only the shifts that leave both contacts on its surface (a box face's, a cylinder's
    side along its axis). Nearest first, so that where a face is hidden (behind a neighbour) a
    pad can still find where it is seen."""
    steps = int(np.ceil(float(primitive.dims.max()) / 2 / step))
    line = points[1] - points[0]
    line = line / np.linalg.norm(line)
    down = approach_direction(points, up)
    across = [down, np.cross(line, down)]
    # The primitive's own axes across the line too: a cylinder's side runs along its axis only,
    # and a fitted axis is never exactly level, so the shifts from above or across miss it.
    for axis in primitive.rotation.T:
        if abs(axis @ line) < 1e-6 and all(abs(axis @ d) < 1 - 1e-6 for d in across):
            across.append(axis)
    shifted = [points] + [points + step * k * sign * direction
                          for k in range(1, steps + 1) for direction in across for sign in (1, -1)]
    return [p for p in shifted if on_surface(primitive, p)]


def within_reach(primitive: Primitive, points: np.ndarray, approach: np.ndarray,
                 gripper: Gripper) -> np.ndarray | None:
    """The pair moved back along the approach as far as needed for the palm to clear the
    primitive (as far as its mesh reaches against the approach: a box's frame would overstate a
    sphere's or a cylinder's turned about its axis) with the pads' centres at the contacts; None
    when that leaves the primitive's surface."""
    behind = float(np.max((primitive.mesh()[0] - points.mean(axis=0)) @ -approach))
    depth = gripper.finger_length - gripper.pad_size / 2
    if behind <= depth:
        return points
    moved = points - approach * (behind - depth)
    return moved if on_surface(primitive, moved) else None


def clears_support(points: np.ndarray, approach: np.ndarray, up, support: float,
                   gripper: Gripper) -> bool:
    """Whether both pads (squares of pad_size centred at the contacts, across the grasp line) stay
    SUPPORT_CLEARANCE above `support`, the height along "up" of what the object rests on."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    line = (points[1] - points[0]) / np.linalg.norm(points[1] - points[0])
    below = gripper.pad_size / 2 * (abs(approach @ up) + abs(np.cross(line, approach) @ up))
    return float(np.min(points @ up)) - below >= support + SUPPORT_CLEARANCE


def on_surface(primitive: Primitive, points: np.ndarray) -> bool:
    return primitive.surface_distance(points).max() <= 1e-9 * max(float(primitive.dims.max()), 1)


def ranked_grasps(primitive: Primitive, up, mass_centre, gripper: Gripper = Gripper(),
                  viewpoint=None, support: float | None = None) -> list[Grasp]:
    """Every candidate pair, slid and approached each way, moved within the fingers' reach, kept
    clear of the `support` the object rests on (its height along `up`; default the primitive's
    lowest point: a fit's hidden bottom can end above the table), scored; best first.

    Among equal scores (a cylinder's diameters, a box's pairs through its centre), with the
    sensor's `viewpoint`, the line most across the line of sight comes first: its pads land on
    the silhouette, where one view measures the surface, not one in front and one behind; other
    ties keep the unshifted pair and the approach from above first."""
    if support is None:
        support = float(np.min(primitive.mesh()[0] @ (np.asarray(up, float) / np.linalg.norm(up))))
    placed = [(reached, normals, approach)
              for points, normals in candidates(primitive, up, mass_centre)
              for shifted in slides(primitive, points, up, gripper.pad_size / 2)
              for approach in approach_options(shifted, up)
              if (reached := within_reach(primitive, shifted, approach, gripper)) is not None
              and clears_support(reached, approach, up, support, gripper)]
    scores: dict[bytes, float] = {}  # the approaches of a pair share its score
    grasps = [Grasp(points, normals, float(np.linalg.norm(points[1] - points[0])),
                    scores.setdefault(points.tobytes() + normals.tobytes(),
                                      score(points, normals, mass_centre, gripper)), approach)
              for points, normals, approach in placed]
    if viewpoint is None:
        return sorted(grasps, key=lambda g: -g.score)
    return sorted(grasps, key=lambda g: (-round(g.score, 6),
                                         round(along_sight(g, viewpoint), 2)))


def along_sight(grasp: Grasp, viewpoint) -> float:
    """|cos| of the angle between the grasp line and the line of sight to its middle."""
    sight = np.asarray(viewpoint, float) - grasp.points.mean(axis=0)
    line = grasp.points[1] - grasp.points[0]
    return abs(float(line @ sight)) / max(float(np.linalg.norm(line) * np.linalg.norm(sight)),
                                          1e-12)


def best_grasp(primitive: Primitive, up, mass_centre, gripper: Gripper = Gripper()) -> Grasp | None:
    """The best-scoring candidate, or None when none scores above 0."""
    best = ranked_grasps(primitive, up, mass_centre, gripper)[:1]
    return best[0] if best and best[0].score > 0 else None
