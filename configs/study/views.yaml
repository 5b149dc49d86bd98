# @package _global_
# python train.py -m study=views: one partial view per shape (dataset=thesis) against 4-7 merged
# (dataset=merged_views, the thesis' training data). The corruption suite needs one-view shapes,
# so the merged runs have no corruption figure.
defaults:
  - common
hydra:
  sweep:
    dir: multirun/study/views
  sweeper:
    params:
      seed: 0,1,2
      dataset: thesis,merged_views
