# @package _global_
# python train.py -m study=proportions: the thesis' 8:8:4:6, uniform and two skewed sets, three
# seeds (per-class recall is the point: `make study-proportions` tabulates it).
defaults:
  - common
hydra:
  sweep:
    dir: multirun/study/proportions
  sweeper:
    params:
      seed: 0,1,2
      proportions: thesis,uniform,scarce_cones,cube_heavy
