"""The MJCF model of a grasp trial, built as an XML string: the table, the objects and the gripper.

The table is a plane at z = 0 (world z up). Each object is a free body with its true mesh; the
meshes are convex, so MuJoCo's convex-hull collision is exact, and its mass follows from the
mesh's volume and the density. The gripper is a free palm welded to a mocap "wrist" that the
trial moves as a robot arm would (a mocap body has no velocity, so friction could not drag an
object along with fingers mounted on one), with two fingers on slide joints, coupled so they
close symmetrically. Each finger is a link and a square pad of `pad_size` at its tip; both touch
with the trial's friction. A position servo per finger holds the opening and, told to close,
presses with at most the closing force (its force range).

Palm frame: x along the grasp line (finger 0 at -x, finger 1 at +x), z pointing back against the
approach, so the fingers hang along -z; the pads' centres lie `finger_length - pad_size / 2` below
the palm.
"""

from dataclasses import dataclass

import mujoco
import numpy as np

from pipeline.grasping import Gripper

TABLE = "table"
PALM = "palm"
WRIST = "wrist"  # the mocap target the palm is welded to
FINGERS = ("finger0", "finger1")
FINGER_MASS = 0.05
SERVO_SATURATION = 0.002  # m short of a closed grip at which the servo presses with full force
CLOSING_SPEED = 0.1  # m/s of each finger under the full force: the joints' damping sets it


@dataclass(frozen=True)
class Physics:
    """What the model needs of a trial: contact friction at the fingers, object density
    (kg/m^3), closing force (N) and the integration timestep (s)."""

    friction: float
    density: float
    force: float
    timestep: float


def object_name(index: int) -> str:
    return f"object{index}"


def build(meshes, gripper: Gripper, physics: Physics) -> mujoco.MjModel:
    """The compiled model of `meshes` (world-frame (vertices, triangles), one per object) on the
    table with the gripper, fully open, at the origin (move it through `data.mocap_pos/quat`;
    place it through `place_palm`)."""
    assets = "\n".join(_mesh_asset(i, mesh) for i, mesh in enumerate(meshes))
    bodies = "\n".join(_object_body(i, mesh, physics.density) for i, mesh in enumerate(meshes))
    xml = f"""
<mujoco model="grasp trial">
  <option timestep="{physics.timestep}" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <visual><global offwidth="1280" offheight="960"/></visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.92 0.94 0.97" rgb2="0.62 0.67 0.72"
             width="32" height="32"/>
{assets}
  </asset>
  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="{TABLE}" type="plane" size="1 1 0.01" rgba="0.75 0.72 0.68 1"/>
{bodies}
{_gripper_body(gripper, physics)}
  </worldbody>
  <equality>
    <joint joint1="{FINGERS[0]}" joint2="{FINGERS[1]}"/>
    <weld body1="{PALM}" body2="{WRIST}" solref="0.01 1"/>
  </equality>
  <actuator>
{_finger_servos(gripper, physics)}
  </actuator>
</mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def _numbers(values) -> str:
    return " ".join(f"{v:.6g}" for v in np.asarray(values, float).ravel())


def _mesh_asset(index: int, mesh) -> str:
    vertices, triangles = mesh
    local = np.asarray(vertices, float) - np.asarray(vertices, float).mean(axis=0)
    return (f'    <mesh name="{object_name(index)}" vertex="{_numbers(local)}" '
            f'face="{" ".join(map(str, np.asarray(triangles).ravel()))}"/>')


def _object_body(index: int, mesh, density: float) -> str:
    name = object_name(index)
    centre = np.asarray(mesh[0], float).mean(axis=0)
    return (f'    <body name="{name}" pos="{_numbers(centre)}"><freejoint/>'
            f'<geom name="{name}" type="mesh" mesh="{name}" density="{density}" '
            f'rgba="0.3 0.55 0.8 1"/></body>')


def _gripper_body(gripper: Gripper, physics: Physics) -> str:
    half_open = gripper.max_width / 2
    t, pad, length = gripper.finger_thickness, gripper.pad_size, gripper.finger_length
    palm = gripper.palm_thickness
    link = length - pad
    # The pads set the friction of every finger contact (priority), with torsional friction over
    # a patch of a quarter pad (condim 4: soft contacts, as in Nguyen's two-finger closure).
    touch = (f'friction="{physics.friction} {physics.friction * pad / 4} 0.0001" condim="4" '
             f'priority="1"')
    fingers = []
    for side, name in zip((-1, 1), FINGERS, strict=True):
        fingers.append(f"""
      <body name="{name}" pos="{side * (half_open + t / 2)} 0 0" gravcomp="1">
        <joint name="{name}" type="slide" axis="{-side} 0 0" range="0 {finger_travel(gripper)}"
               damping="{physics.force / CLOSING_SPEED}"/>
        <inertial pos="0 0 {-length / 2}" mass="{FINGER_MASS}" diaginertia="1e-5 1e-5 1e-5"/>
        <geom name="{name}_link" type="box" size="{t / 2} {pad / 2} {link / 2}"
              pos="0 0 {-link / 2}" {touch} rgba="0.35 0.35 0.38 1"/>
        <geom name="{name}_pad" type="box" size="{t / 2} {pad / 2} {pad / 2}"
              pos="0 0 {-(length - pad / 2)}" {touch} rgba="0.85 0.35 0.2 1"/>
      </body>""")
    return f"""    <body name="{WRIST}" mocap="true"/>
    <body name="{PALM}" gravcomp="1"><freejoint/>
      <geom name="{PALM}" type="box" size="{half_open + t} {pad / 2} {palm / 2}"
            pos="0 0 {palm / 2}" rgba="0.35 0.35 0.38 1"/>{"".join(fingers)}
    </body>"""


def _finger_servos(gripper: Gripper, physics: Physics) -> str:
    # Stiff enough to press with the full force 2 mm short of its target; the joints' damping
    # (implicit, so stable at any timestep) keeps it from slamming the fingers shut.
    kp = physics.force / SERVO_SATURATION
    return "\n".join(
        f'    <position name="{name}" joint="{name}" kp="{kp:.6g}" '
        f'forcerange="{-physics.force} {physics.force}" forcelimited="true"/>'
        for name in FINGERS)


def finger_travel(gripper: Gripper) -> float:
    """How far each finger slides from fully open to fully closed."""
    return (gripper.max_width - gripper.min_width) / 2


def closing(gripper: Gripper, opening: float) -> float:
    """The finger joint position (each finger's slide from fully open) for a given opening."""
    return (gripper.max_width - opening) / 2


def opening(gripper: Gripper, finger_position: float) -> float:
    """The gap between the pads for a finger joint position."""
    return gripper.max_width - 2 * finger_position


def place_palm(model: mujoco.MjModel, data: mujoco.MjData, position, quat) -> None:
    """Put the palm and its wrist target at a pose, at rest."""
    data.mocap_pos[0], data.mocap_quat[0] = position, quat
    joint = model.body_jntadr[model.body(PALM).id]
    address, dof = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    data.qpos[address:address + 7] = np.concatenate([position, quat])
    data.qvel[dof:dof + 6] = 0.0


def palm_pose(grasp_points: np.ndarray, approach: np.ndarray, gripper: Gripper):
    """The palm's position and quaternion with the pads' centres on the grasp's contacts."""
    line = grasp_points[1] - grasp_points[0]
    x = line / np.linalg.norm(line)
    z = -(approach - (approach @ x) * x)
    z /= np.linalg.norm(z)
    rotation = np.column_stack([x, np.cross(z, x), z])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.ravel())
    centre = grasp_points.mean(axis=0)
    return centre + z * (gripper.finger_length - gripper.pad_size / 2), quat
