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
tabletop: {}          # shapes.scenes.SceneSpec overrides
trial: {}             # graspsim.trial.TrialSpec overrides: friction, density, force, ...

hydra:
  run:
    dir: outputs/grasp_sim/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
