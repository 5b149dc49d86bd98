# python -m pipeline input=PATH: scenes to objects, classes, primitives and grasping points.
# Parameters: chain/default.yaml; lengths from sensor=kinect (default) or sensor=laser.
defaults:
  - _self_
  - chain: default
  - override hydra/job_logging: disabled

input: null
checkpoint: default
merge: false          # a list of files is several views of one scene

hydra:
  run:
    dir: outputs/pipeline/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
