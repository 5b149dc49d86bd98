# @package _global_
# python train.py -m study=proportions: the thesis' 8:8:4:6, uniform and two skewed sets.
hydra:
  sweeper:
    params:
      proportions: thesis,uniform,scarce_cones,cube_heavy
      seed: 0,1,2
