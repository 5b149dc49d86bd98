# @package _global_
# python train.py -m study=architectures: every model on the thesis data, three seeds.
hydra:
  sweeper:
    params:
      model: thesis,voxnet,resnet,multiview
      seed: 0,1,2
