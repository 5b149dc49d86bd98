# python -m benchmarks.open_set: how well a checkpoint tells the four classes from shapes that are
# none of them (model.openset's scores; shapes.kinds.NEGATIVES' families).
defaults:
  - override hydra/job_logging: disabled
  - _self_

checkpoint: default   # the shipped model, or a training run's folder
symmetric: true       # average the net over its 8 symmetries about up (model.symmetry)
scores: null          # null: every score the model has (not_other needs a model trained with other)
target: 0.05          # false rejection of the four classes the thresholds are set at
clean: true           # set them on validation shapes rendered clean, as the shipped rejector (false: randomized)
size: 400             # shapes of the recipe's validation and test splits (the four classes')
per_family: 60        # shapes of each negative family
families: null        # null: all of shapes.kinds.NEGATIVES; or a list: [torus, bowl]
seed: 0               # the negative shapes' random streams
real: null            # a manifest (../shared/real/manifest.csv): its `other` objects scored too

hydra:
  run:
    dir: outputs/open_set/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
