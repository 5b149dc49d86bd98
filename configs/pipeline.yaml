# python -m pipeline input=PATH: scenes to objects, classes, primitives and grasping points.
# Parameters: scene_pipeline/default.yaml; lengths from lengths=kinect (default) or lengths=laser.
defaults:
  - _self_
  - scene_pipeline: default
  - override hydra/job_logging: disabled

input: null
checkpoint: default
rejector: beside      # open-set rejector (model.openset): beside = the checkpoint folder's
                      # rejector.json if it has one; null: none; or a rejector.json path
symmetric: true      # average the net over its 8 symmetries about up (model.symmetry)
merge: false          # a list of files is several views of one scene

hydra:
  run:
    dir: outputs/pipeline/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
