# @package _global_
# python train.py -m study=architectures: every model on the thesis data, three seeds (the
# geometric baseline, which does not train, is a row of `make study-architectures`' comparison).
defaults:
  - common
hydra:
  sweep:
    dir: multirun/study/architectures
  sweeper:
    params:
      seed: 0,1,2
      model: thesis,voxnet,resnet,multiview,pointnet_small
