# python -m benchmarks.robustness: a checkpoint's accuracy under corruption families at 5
# severities (shapes.corruptions), on its own recipe's test split re-rendered.
defaults:
  - override hydra/job_logging: disabled
  - _self_

checkpoint: default   # the shipped model, a training run's folder, or geometric
symmetric: true       # average the net over its 8 symmetries about up (model.symmetry)
size: 300             # shapes of the recipe's test split
seed: 0               # the corruptions' random streams
families: null        # null: all of shapes.corruptions.FAMILIES; or a list: [rim, noise]

hydra:
  run:
    dir: outputs/robustness/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
