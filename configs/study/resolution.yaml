# @package _global_
# python train.py -m study=resolution: voxel grids of 20^3, 30^3 (the thesis) and 40^3, the
# thesis' future work. The networks adapt their dense layers to the grid.
defaults:
  - common
hydra:
  sweep:
    dir: multirun/study/resolution
  sweeper:
    params:
      seed: 0,1,2
      voxel.size: 20,30,40
