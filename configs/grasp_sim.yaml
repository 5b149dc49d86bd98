# python -m benchmarks.grasp_sim: generated tabletop scenes scanned, run through the pipeline, and
# each object's grasp tried in MuJoCo beside the oracle, random and recovery baselines.
# The pipeline's parameters (its gripper included) come from scene_pipeline/default.yaml.
defaults:
  - _self_
  - scene_pipeline: default
  - override hydra/job_logging: disabled

checkpoint: default
rejector: beside
symmetric: true      # average the net over its 8 symmetries about up (model.symmetry)
scenes: 30            # generated scenes (shapes.scenes)
seed: 0               # scene k is drawn from the stream [seed, k]; tune on another seed
pictures: 8           # of the pipeline's trials, in strip.png
sensor: recorded      # or unrecorded: the pipeline is not told where the camera stood
# Every value below equals the dataclass default it configures (tests/benchmarks/test_grasp_sim.py
# checks it).
tabletop:             # shapes.scenes.SceneSpec (its primitives' sizes and scanner: the defaults)
  objects: [1, 5]     # per scene: a count, or a range low, high
  classes: [cube, cylinder, cone, sphere]
  area: 0.8           # m: side of the square of table the objects stand in
  bumps: 0.0          # m: the floor's height noise
  table_margin: 0.15  # m: how far around the objects the camera sees the table
  views: 1            # merged scans, one camera each
  poses: {standing: 0.5, lying: 0.3, tipped: 0.2}
  touching: 0.3       # chance an object is placed against a neighbour...
  contact_gap: [0.0, 0.003]  # m: ...with a gap drawn from this range
  clearance: 0.03     # m: the least gap of an object placed apart
  lean_deg: [15.0, 35.0]     # a tipped box's tilt from upright
  noise_models: [quadratic, lateral]  # each scene's scanner noise model, drawn from these
  scanner:            # shapes.scanner.ScannerSpec: the tabletop camera's (0.8-1.2 m away)
    pixel_pitch_mrad: 1.6  # between neighbouring rays: a Kinect v1 (8: a 160 x 120 ToF camera)
trial:                # graspsim.trial.TrialSpec
  friction: 0.5       # at the fingers (0.2: wet, slippery)
  density: 500.0      # kg/m^3: the objects' masses from their volume
  force: 20.0         # N: the gripper's closing force
  back: 0.10          # m: the gripper starts this far back along the approach...
  margin: 0.02        # m: ...opened this much wider than the grasp
  lift: 0.15          # m
  approach_s: 0.3
  close_s: 0.3
  lift_s: 0.5
  hold_s: 2.0
  slip_tolerance: 0.03  # m: how far short of the lift the object may end and still be held
  timestep: 0.002     # s: MuJoCo's

hydra:
  run:
    dir: outputs/grasp_sim/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
