# @package _global_
# python train.py -m study=dataset_size: a learning curve, 750 to 48000 training shapes (a quarter
# to 16 times the thesis' 3000; the thesis saw too large a dataset hurt). The epochs stay, so
# bigger sets train longer: at ~200 samples/s on 2 cores the 48000 run alone takes 2 hours.
defaults:
  - common
hydra:
  sweep:
    dir: multirun/study/dataset_size
  sweeper:
    params:
      seed: 0,1,2
      splits.train: 750,1500,3000,6000,12000,24000,48000
