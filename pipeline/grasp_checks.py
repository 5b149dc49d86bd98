"""Checks of a candidate grasp against the scan it was planned on, and the choice among candidates.

A grasp planned on a fitted primitive is only as good as the fit. Before one is accepted, three
checks ask the measured points (the downsampled scene cloud, "up" from segmentation):

- `pad_surface`: each finger pad lands on measured surface of the object. A pad is `seen` when at
  least `min_pad_points` of the object's points lie within `surface_tolerance` of its contact
  patch (a `pad_size` square across the grasp line at the contact). A single view never sees
  both sides of an object, so a pad on a face turned from the sensor (beyond `hidden_deg` from
  the line of sight) may instead meet the measured surface's `edge`: the object's points along
  the finger's path end within `surface_tolerance` of the pad's plane, so the object is as wide
  as the grasp there (both pads may be so: a box seen from in front, gripped across its sides).
- `friction_cone`: at each seen pad, the normal of its points (their plane, by PCA) lies within
  the friction cone, atan(friction) around the grasp line; with no pad seen it is not measured
  (null in result.json). Points that are a strip give no plane: on a face turned from the sensor
  (a sphere's or a cylinder's silhouette, seen edge-on) such a pad is its surface's `edge`.
- `clearance`: the open fingers (at width + `open_margin`, at most the gripper's opening), swept
  from `approach_distance` back along the approach to the contacts, and the space between them
  hold at most `max_intruders` of the scene's other points (the support, the other objects, what
  no object took); the fingers' and the palm behind them, swept in alike, hold none of the
  object's own either (a finger would land on it: the object is wider than the grasp by more than
  the margin on the way in). A single view also hides what lies behind the other objects: the
  fingers' and the palm's way must be clear of the space up to `occluded_depth` behind each of
  their points along its line of sight (sampled every `SHADOW_STEP`), which may be the rest of
  that object.

The pad frame: `line` runs from contact 0 to contact 1, `approach` is the way the gripper moves,
`side` = line x approach runs along the pad's width. `choose_grasp` tries an object's candidates
(`pipeline.grasping.ranked_grasps`) in their ranked order, at most `max_candidates`, and returns
the first that passes, with how many it tried; an object left with none is `GraspRejected` with a
reason: `out_of_reach` where it has no candidate at all (no pair the fingers reach with their
pads clear of the support), `too_wide` or `too_narrow` where none fits the opening,
`no_antipodal_pair`, else the first check its best candidate failed (`no_surface_under_pad`,
`outside_friction_cone`, `approach_blocked`).
"""

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from pipeline import checks
from pipeline.grasping import Grasp, Gripper

CHECKS = ("pad_surface", "friction_cone", "clearance")
FAILURES = {"pad_surface": "no_surface_under_pad", "friction_cone": "outside_friction_cone",
            "clearance": "approach_blocked"}
# A pad's points span a plane when, across the pad, their spread both ways is at least this part
# of a fully seen pad's (pad_size / sqrt(12)): not a strip one grid row wide, whose plane is
# the sensor's noise.
PLANE_SPREAD = 0.25
SHADOW_STEP = 0.01  # m between the points standing in for the space hidden behind an object
OCCLUDER_HEIGHT = 0.01  # m above the support: lower points are the support, which hides nothing


@dataclass(frozen=True)
class ScanCheckSpec:
    """Tolerances of the scan checks (metres, points)."""

    # A pad's points may lie this far off its patch: the 4 mm voxel grid puts a point up to 2 mm
    # off the surface, and Kinect noise at 1-1.5 m adds 2-4 mm.
    surface_tolerance: float = 0.006
    min_pad_points: int = 4  # about a sixth of a fully seen 2 cm pad at 4 mm spacing
    approach_distance: float = 0.1  # the gripper starts this far back along the approach
    open_margin: float = 0.02  # the fingers open this much wider than the grasp
    # A face this far from facing the sensor is seen edge-on or not at all.
    hidden_deg: float = 75.0
    max_intruders: int = 3  # other points tolerated in the fingers' path (noise, stray pixels)
    # Unseen space this far behind another object's points may be that object (0: free).
    occluded_depth: float = 0.05
    max_candidates: int = 300  # tried per object, best first

    def __post_init__(self):
        for name in ("surface_tolerance", "approach_distance"):
            checks.positive(name, getattr(self, name))
        checks.non_negative("open_margin", self.open_margin)
        checks.non_negative("occluded_depth", self.occluded_depth)
        checks.angle("hidden_deg", self.hidden_deg)
        checks.count("min_pad_points", self.min_pad_points, least=3)
        checks.count("max_intruders", self.max_intruders, least=0)
        checks.count("max_candidates", self.max_candidates)


@dataclass(frozen=True)
class ScanView:
    """What the checks of one object see: its own points, everyone else's near it, where the
    sensor saw them from, and the space the others may hide behind them (`hidden`: `shadows`'
    points)."""

    own: np.ndarray
    others: np.ndarray
    viewpoint: np.ndarray
    hidden: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


@dataclass(frozen=True)
class Outcome:
    """The first check a grasp failed (None: all passed) and each pad's evidence (`seen`, `edge`,
    or None: none)."""

    failed: str | None
    pads: tuple[str | None, str | None]


@dataclass(frozen=True)
class Choice:
    """The first candidate that passed every check, its outcome and how many were tried."""

    grasp: Grasp
    pads: tuple[str, str]
    failures: tuple[str, ...]  # of the candidates tried before it, in order


@dataclass(frozen=True)
class GraspRejected:
    """No candidate passed: `reason` is why the best one failed."""

    reason: str
    failures: tuple[str, ...]  # of the candidates tried, in order


def scan_view(points: np.ndarray, own: np.ndarray, viewpoint, centre, reach: float, up,
              support: float, occluded_depth: float, artefacts=()) -> ScanView:
    """The object's points (`own`: indices into `points`) and the other points within `reach` of
    `centre` (the rest cannot meet a gripper that close) but the sensor's `artefacts` (indices);
    the `shadows` of those of them more than OCCLUDER_HEIGHT above the `support` (its height
    along `up`) are what they hide."""
    ignored = np.zeros(len(points), bool)
    ignored[own] = True
    ignored[np.asarray(artefacts, int)] = True
    near = np.linalg.norm(points - np.asarray(centre, float), axis=1) <= reach
    others = points[near & ~ignored]
    above = others @ np.asarray(up, float) > support + OCCLUDER_HEIGHT
    viewpoint = np.asarray(viewpoint, float)
    return ScanView(points[own], others, viewpoint,
                    shadows(others[above], viewpoint, occluded_depth))


def shadows(occluders: np.ndarray, viewpoint: np.ndarray, depth: float) -> np.ndarray:
    """Points standing in for the space the occluders hide from the sensor at `viewpoint`:
    along each one's line of sight, every SHADOW_STEP up to `depth` behind it."""
    steps = np.arange(1, round(depth / SHADOW_STEP) + 1) * SHADOW_STEP
    if not len(steps) or not len(occluders):
        return np.zeros((0, 3))
    rays = occluders - viewpoint
    rays /= np.maximum(np.linalg.norm(rays, axis=1, keepdims=True), 1e-12)
    return (occluders[:, None] + steps[None, :, None] * rays[:, None]).reshape(-1, 3)


def gripper_reach(primitive_dims, gripper: Gripper, spec: ScanCheckSpec) -> float:
    """How far from the primitive's centre a gripper planned on it can reach on its way in."""
    return float(np.linalg.norm(primitive_dims) / 2 + gripper.max_width + spec.open_margin
                 + gripper.finger_thickness + gripper.finger_length + spec.approach_distance)


def pad_frame(grasp: Grasp) -> np.ndarray:
    """Rows: the grasp line (contact 0 -> 1), the approach, the side (line x approach)."""
    line = (grasp.points[1] - grasp.points[0]) / grasp.width
    return np.stack([line, grasp.approach, np.cross(line, grasp.approach)])


def pad_points(local: np.ndarray, pad_size: float, tolerance: float) -> np.ndarray:
    """Which points (in a contact's pad frame) lie within `tolerance` of its square pad."""
    beyond = np.maximum(np.abs(local[:, 1:]) - pad_size / 2, 0)
    return np.hypot(local[:, 0], np.linalg.norm(beyond, axis=1)) <= tolerance


def edge_reached(local: np.ndarray, outward: float, gripper: Gripper, tolerance: float) -> bool:
    """Whether the points (in a contact's pad frame) as deep as the finger reaches end within
    `tolerance` of the pad's plane (`outward`: the sign of the line that leaves the object
    there): the measured surface is as wide as the grasp, though not at the pad itself."""
    path = ((local[:, 1] <= gripper.pad_size / 2)
            & (local[:, 1] >= gripper.pad_size / 2 - gripper.finger_length))
    return bool(path.any()) and abs(float((outward * local[path, 0]).max())) <= tolerance


def pad_evidence(grasp: Grasp, view: ScanView, gripper: Gripper,
                 spec: ScanCheckSpec) -> list[tuple[str | None, np.ndarray]]:
    """Per contact: `seen`, `edge` or None (see the module's docstring), and the points on its
    pad."""
    frame = pad_frame(grasp)
    hidden = np.cos(np.radians(spec.hidden_deg))
    evidence = []
    for contact, normal, outward in zip(grasp.points, grasp.normals, (-1.0, 1.0), strict=True):
        local = (view.own - contact) @ frame.T
        near = pad_points(local, gripper.pad_size, spec.surface_tolerance)
        on_pad = view.own[near]
        sight = view.viewpoint - contact
        turned_away = normal @ sight < hidden * np.linalg.norm(sight)
        enough = len(on_pad) >= spec.min_pad_points
        if enough and (not turned_away or spans_pad(local[near, 1:], gripper.pad_size)):
            evidence.append(("seen", on_pad))
        elif turned_away and (enough or edge_reached(local, outward, gripper,
                                                     spec.surface_tolerance)):
            evidence.append(("edge", on_pad))
        else:
            evidence.append((None, on_pad))
    return evidence


def spans_pad(across: np.ndarray, pad_size: float) -> bool:
    """Whether points on a pad (their coordinates across it: along the approach and the side)
    spread both ways as PLANE_SPREAD asks."""
    least = np.linalg.eigvalsh(np.cov((across - across.mean(axis=0)).T))[0]
    return bool(np.sqrt(max(least, 0.0)) >= PLANE_SPREAD * pad_size / np.sqrt(12))


def plane_normal(points: np.ndarray) -> np.ndarray:
    """The unit normal of the points' best plane (their covariance's least eigenvector)."""
    _, vectors = np.linalg.eigh(np.cov((points - points.mean(axis=0)).T))
    return vectors[:, 0]


def within_cone(normal: np.ndarray, line: np.ndarray, friction: float) -> bool:
    """Whether the normal's line lies within atan(friction) of the grasp line (either sense: a
    measured normal's sign is arbitrary; the pad's side of the surface is known)."""
    return bool(np.arccos(min(abs(float(normal @ line)), 1.0)) <= np.arctan(friction))


def swept_boxes(grasp: Grasp, gripper: Gripper, spec: ScanCheckSpec) -> dict[str, np.ndarray]:
    """The regions the open gripper passes through on its way in, as (low, high) bounds in the
    pad frame centred between the contacts (3 x 2 each): `fingers` swept from approach_distance
    back and the space `between` them at the end, which only other points may not enter, and
    the `palm` (`palm_thickness`, across the gripper's whole opening) swept in behind them; in the
    fingers' and the palm's the object's own points count too."""
    half = min(grasp.width + spec.open_margin, gripper.max_width) / 2  # as far as they open
    tip = gripper.pad_size / 2  # the fingertip leads the pad's centre by half a pad
    back = tip - gripper.finger_length
    start = back - spec.approach_distance
    side = (-gripper.pad_size / 2, gripper.pad_size / 2)
    outer = half + gripper.finger_thickness
    palm = gripper.max_width / 2 + gripper.finger_thickness
    return {"fingers": np.array([[(-outer, -half), (start, tip), side],
                                 [(half, outer), (start, tip), side]]),
            "between": np.array([[(-half, half), (back, tip), side]]),
            "palm": np.array([[(-palm, palm), (start - gripper.palm_thickness, back), side]])}


def intruders(view: ScanView, grasp: Grasp, gripper: Gripper, spec: ScanCheckSpec) -> int:
    """How many points lie in the open gripper's way (`swept_boxes`): the others anywhere in it,
    the object's own and the `hidden` ones in the fingers' and the palm's."""
    boxes = swept_boxes(grasp, gripper, spec)
    frame, centre = pad_frame(grasp), grasp.points.mean(axis=0)
    others = inside(view.others, centre, frame, np.concatenate(list(boxes.values())))
    solid = np.concatenate([view.own, view.hidden])
    return others + inside(solid, centre, frame, np.concatenate([boxes["fingers"], boxes["palm"]]))


def inside(points: np.ndarray, centre, frame: np.ndarray, boxes: np.ndarray) -> int:
    """How many points lie in any of the boxes (pad-frame bounds about `centre`)."""
    side = (points - centre) @ frame[2]
    # All the boxes lie in one slab across the side axis: the rest need no more work.
    slab = points[(side >= boxes[:, 2, 0].min()) & (side <= boxes[:, 2, 1].max())]
    local = (slab - centre) @ frame.T
    hit = np.zeros(len(slab), bool)
    for box in boxes:
        hit |= np.all((local >= box[:, 0]) & (local <= box[:, 1]), axis=1)
    return int(hit.sum())


def is_clear(grasp: Grasp, view: ScanView, gripper: Gripper, spec: ScanCheckSpec) -> bool:
    """The `clearance` check: at most max_intruders points in the open gripper's way."""
    return intruders(view, grasp, gripper, spec) <= spec.max_intruders


def check_grasp(grasp: Grasp, view: ScanView, gripper: Gripper, spec: ScanCheckSpec) -> Outcome:
    """The checks in CHECKS order, up to the first that fails."""
    evidence = pad_evidence(grasp, view, gripper, spec)
    kinds = tuple(kind for kind, _ in evidence)
    line = pad_frame(grasp)[0]
    if None in kinds:
        return Outcome("pad_surface", kinds)
    if not all(within_cone(plane_normal(points), line, gripper.friction)
               for kind, points in evidence if kind == "seen"):
        return Outcome("friction_cone", kinds)
    if not is_clear(grasp, view, gripper, spec):
        return Outcome("clearance", kinds)
    return Outcome(None, kinds)


def choose_grasp(candidates: list[Grasp], view: ScanView, gripper: Gripper,
                 spec: ScanCheckSpec) -> Choice | GraspRejected:
    """The first of `candidates` (best first, as `ranked_grasps` orders them) that passes the
    checks, or why none did. Their order is kept: re-sorting by score alone would undo the ranking's
    tie-breaks. Candidates scoring 0 (not fitting the opening, or not antipodal) are never tried."""
    scored = [g for g in candidates if g.score > 0]
    if not scored:
        return GraspRejected(unscored_reason(candidates, gripper), ())
    reasons = []
    for grasp in scored[:spec.max_candidates]:
        outcome = check_grasp(grasp, view, gripper, spec)
        if outcome.failed is None:
            return Choice(grasp, outcome.pads, tuple(reasons))
        reasons.append(FAILURES[outcome.failed])
    return GraspRejected(reasons[0], tuple(reasons))


def unscored_reason(candidates: list[Grasp], gripper: Gripper) -> str:
    """Why no candidate scored: there is none, all are wider than the opening, all narrower, or
    none is antipodal."""
    if not candidates:
        return "out_of_reach"
    widths = [g.width for g in candidates]
    if min(widths) > gripper.max_width:
        return "too_wide"
    if max(widths) < gripper.min_width:
        return "too_narrow"
    return "no_antipodal_pair"


def grasp_fields(chosen: Choice | GraspRejected) -> dict:
    """An object's grasp in result.json: `grasp` (points, normals, width, score, approach, each
    pad's evidence, `checks`: name -> true, or null where not measured, `candidates`) and
    `grasp_rejected` null; or `grasp` null and `grasp_rejected` with the `reason` and
    `candidates`. `candidates`: how many were `tried`, why the best one failed (`best_failed`,
    null: it passed or none was tried) and the failure reasons of those `rejected` (reason:
    count)."""
    failures = chosen.failures
    tried = {"tried": len(failures) + isinstance(chosen, Choice),
             "best_failed": failures[0] if failures else None, "rejected": dict(Counter(failures))}
    if isinstance(chosen, GraspRejected):
        return {"grasp": None, "grasp_rejected": {"reason": chosen.reason, "candidates": tried}}
    grasp = chosen.grasp
    return {"grasp": {"points": grasp.points.tolist(), "normals": grasp.normals.tolist(),
                      "width": grasp.width, "score": grasp.score,
                      "approach": grasp.approach.tolist(), "pads": list(chosen.pads),
                      "checks": {name: name != "friction_cone" or "seen" in chosen.pads or None
                                 for name in CHECKS},
                      "candidates": tried},
            "grasp_rejected": None}
