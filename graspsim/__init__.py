"""Grasp trials in simulation: a parallel-jaw gripper, the table and the true objects in MuJoCo
(`mjcf`), a trial that closes the gripper on a proposed grasp and lifts (`trial`), the analytic
force-closure check on the true mesh (`closure`) and a picture of a trial (`picture`).

The pipeline never imports this package; it needs the `sim` extra (mujoco). Offscreen rendering
runs headless on EGL unless the user chose a GL backend (MUJOCO_GL), which MuJoCo reads when it is
first imported, hence here.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
