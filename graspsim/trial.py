"""One grasp trial in MuJoCo: approach, close, lift, hold; success or the reason it failed.

The gripper starts `back` behind the grasp pose along the approach direction with its fingers
open (the grasp's width plus `margin`, at most the gripper's opening), moves in to the pose, closes
with the set force, lifts `lift` straight up and holds for `hold_s`. Every object of the scene is
in the model, so neighbours can be hit. The reasons a trial fails, checked in this order:

- `no_grasp`: no grasp was proposed (the caller passes None);
- `collision`: on the approach the gripper touched anything (the table, a neighbour, or the
  target before its fingers closed: a finger landing on it), or while closing the table or a
  neighbour (`collided_with` says which it touched first: `table`, `neighbour` or `target`);
- `missed`: once closed, the target is not between both fingers (closed on air, or on one side);
- `slipped`: at the end of the lift the object had not risen with the fingers (within
  `slip_tolerance`): it slid through them or stayed on the table;
- `dropped`: it rose with them but by the end of the hold fell out or sank by more than
  `slip_tolerance`.
"""

import time
from dataclasses import dataclass

import mujoco
import numpy as np

from graspsim import mjcf
from pipeline import checks
from pipeline.grasping import Grasp, Gripper
from shapes import InputError

REASONS = ("no_grasp", "collision", "missed", "slipped", "dropped")
DEFAULT_GRIPPER = Gripper()
PARKED = np.array([0.0, 0.0, 1.0])  # where the gripper waits when no grasp was proposed


@dataclass(frozen=True)
class TrialSpec:
    """Physics and motion of a trial: friction at the fingers, object density (kg/m^3), closing
    force (N); distances in metres, durations in seconds."""

    friction: float = DEFAULT_GRIPPER.friction
    density: float = 500.0
    force: float = 20.0
    back: float = 0.10
    margin: float = 0.02
    lift: float = 0.15
    approach_s: float = 0.3
    close_s: float = 0.3
    lift_s: float = 0.5
    hold_s: float = 2.0
    slip_tolerance: float = 0.03
    timestep: float = 0.002

    def __post_init__(self):
        for name in ("friction", "density", "force", "back", "lift", "approach_s", "close_s",
                     "lift_s", "slip_tolerance", "timestep"):
            checks.positive(name, getattr(self, name))
        for name in ("margin", "hold_s"):
            checks.non_negative(name, getattr(self, name))
        checks.ordered("slip_tolerance", self.slip_tolerance, "lift", self.lift,
                       strict=True)
        checks.ordered("timestep", self.timestep, "approach_s", self.approach_s)


@dataclass(frozen=True)
class TrialResult:
    """success, or the reason it failed (one of REASONS); the target's rise (m, its centre of
    mass from the start to the end of the trial or of the phase that failed); how far it had moved
    when the fingers began to close (m: it was pushed on the approach, or toppled on its own, as
    a shape posed leaning on an edge does); the final gap between the pads (m), the target's
    mass (kg), simulated and CPU seconds; for a collision, what the gripper touched (`table`,
    `neighbour` or `target`; "" otherwise)."""

    success: bool
    reason: str | None
    object_rise: float
    drift: float
    final_gap: float
    object_mass: float
    sim_s: float
    cpu_s: float
    collided_with: str = ""


@dataclass
class Trial:
    """A finished trial: its result, and the model and data in their final state (for pictures)."""

    result: TrialResult
    model: mujoco.MjModel
    data: mujoco.MjData
    target: int


class _Run:
    """A trial's model and data and the questions the phases ask of them."""

    def __init__(self, objects, target: int, gripper: Gripper, spec: TrialSpec):
        if not 0 <= target < len(objects):
            raise InputError(f"target must index the {len(objects)} objects, got {target}")
        physics = mjcf.Physics(spec.friction, spec.density, spec.force, spec.timestep)
        self.model = mjcf.build([o.mesh() for o in objects], gripper, physics)
        self.data = mujoco.MjData(self.model)
        self.gripper, self.spec = gripper, spec
        self.body = self.model.body(mjcf.object_name(target)).id
        gripper_bodies = [self.model.body(n).id for n in (mjcf.PALM, *mjcf.FINGERS)]
        self.gripper_geoms = np.flatnonzero(np.isin(self.model.geom_bodyid, gripper_bodies))
        self.finger_geoms = [np.flatnonzero(self.model.geom_bodyid == self.model.body(n).id)
                             for n in mjcf.FINGERS]
        self.target_geom = self.model.geom(mjcf.object_name(target)).id
        self.finger_qpos = [self.model.jnt_qposadr[self.model.joint(n).id] for n in mjcf.FINGERS]
        self.table_geom = self.model.geom(mjcf.TABLE).id
        self.collided_with = ""

    def pose_gripper(self, position, quat, finger_position: float) -> None:
        mjcf.place_palm(self.model, self.data, position, quat)
        self.data.qpos[self.finger_qpos] = finger_position
        self.data.ctrl[:] = finger_position
        mujoco.mj_forward(self.model, self.data)
        self.start = self.centre()
        self.drift = 0.0

    def move(self, start, end, seconds: float, forbidden=None) -> bool:
        """Move the palm from `start` to `end` at constant speed over `seconds`; False (stopped
        there) as soon as a gripper geom touches one of `forbidden` (None: any geom)."""
        steps = max(1, round(seconds / self.model.opt.timestep))
        for step in range(1, steps + 1):
            self.data.mocap_pos[0] = start + (end - start) * step / steps
            mujoco.mj_step(self.model, self.data)
            if self.gripper_touches(forbidden):
                return False
        return True

    def gripper_touches(self, forbidden) -> bool:
        """Whether a gripper geom touches one of `forbidden` (None: any geom); the first one
        touched is kept in `collided_with`."""
        pairs = self._contact_pairs()
        ours = np.isin(pairs, self.gripper_geoms)
        others = pairs[:, ::-1][ours]  # the geom on the other side of each gripper contact
        others = others[~np.isin(others, self.gripper_geoms)]
        if forbidden is not None:
            others = others[np.isin(others, forbidden)]
        if len(others):
            self.collided_with = self._kind_of(int(others[0]))
        return bool(len(others))

    def _kind_of(self, geom: int) -> str:
        if geom == self.table_geom:
            return "table"
        return "target" if geom == self.target_geom else "neighbour"

    def _contact_pairs(self) -> np.ndarray:
        n = self.data.ncon
        return np.stack([self.data.contact.geom1[:n], self.data.contact.geom2[:n]], axis=1)

    def held(self) -> bool:
        """The target touches both fingers."""
        pairs = self._contact_pairs()
        with_target = pairs[(pairs == self.target_geom).any(axis=1)]
        return all(np.isin(with_target, finger).any() for finger in self.finger_geoms)

    def centre(self) -> np.ndarray:
        return self.data.xipos[self.body].copy()

    def rise(self) -> float:
        return float(self.centre()[2] - self.start[2])

    def result(self, reason: str | None, cpu_start: float) -> TrialResult:
        gap = mjcf.opening(self.gripper, float(self.data.qpos[self.finger_qpos[0]]))
        return TrialResult(reason is None, reason, self.rise(), self.drift, gap,
                           float(self.model.body_subtreemass[self.body]), float(self.data.time),
                           time.process_time() - cpu_start,
                           self.collided_with if reason == "collision" else "")


def run_trial(objects, target: int, grasp: Grasp | None, gripper: Gripper = DEFAULT_GRIPPER,
              spec: TrialSpec = TrialSpec()) -> Trial:
    """Try `grasp` on `objects[target]` (objects: anything with a world-frame `.mesh()`, e.g.
    `shapes.primitives.Primitive`, resting on the table at z = 0)."""
    cpu_start = time.process_time()
    run = _Run(objects, target, gripper, spec)

    def done(reason: str | None) -> Trial:
        return Trial(run.result(reason, cpu_start), run.model, run.data, target)

    if grasp is None:
        run.pose_gripper(PARKED, np.array([1.0, 0, 0, 0]), 0.0)
        return done("no_grasp")
    approach = np.asarray(grasp.approach, float)
    pose, quat = mjcf.palm_pose(np.asarray(grasp.points, float), approach, gripper)
    start = pose - approach / np.linalg.norm(approach) * spec.back
    run.pose_gripper(start, quat, mjcf.closing(
        gripper, min(grasp.width + spec.margin, gripper.max_width)))
    if run.gripper_touches(None) or not run.move(start, pose, spec.approach_s):
        return done("collision")
    run.drift = float(np.linalg.norm(run.centre() - run.start))
    run.data.ctrl[:] = mjcf.finger_travel(gripper)
    neighbours = np.setdiff1d(np.arange(run.model.ngeom), [*run.gripper_geoms, run.target_geom])
    if not run.move(pose, pose, spec.close_s, forbidden=neighbours):
        return done("collision")
    if not run.held():
        return done("missed")
    lifted = pose + np.array([0.0, 0.0, spec.lift])
    run.move(pose, lifted, spec.lift_s, forbidden=[])
    if run.rise() < spec.lift - spec.slip_tolerance:
        return done("slipped")
    run.move(lifted, lifted, spec.hold_s, forbidden=[])
    if not run.held() or run.rise() < spec.lift - spec.slip_tolerance:
        return done("dropped")
    return done(None)
