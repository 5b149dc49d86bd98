# @package _global_
# python train.py -m study=resolution: voxel grids of 20^3, 30^3 (the thesis) and 40^3, the
# thesis' future work. The networks adapt their dense layers to the grid.
hydra:
  sweeper:
    params:
      voxel.size: 20,30,40
      seed: 0,1
