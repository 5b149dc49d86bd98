# @package _global_
# python train.py -m study=dataset_size: training shapes from a quarter to four times the thesis'
# 3000 (the thesis saw too large a dataset hurt; here the epochs stay, so bigger sets train longer).
hydra:
  sweeper:
    params:
      splits.train: 750,1500,3000,6000,12000
      seed: 0,1
