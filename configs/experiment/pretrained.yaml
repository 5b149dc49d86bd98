# @package _global_
# The first member of the ensemble shipped as `checkpoint=default` (model/pretrained/default; all
# four members and the ensemble: `make pretrained`):
#   python train.py experiment=pretrained
# The thesis net on the thesis dataset's recipe (8:8:4:6) with the robustness benchmark's effects
# drawn into its training and validation shapes (configs/randomize/robust.yaml; the test split
# stays clean), 24000/2000/1000 shapes, 20 epochs with a warm-up and cosine schedule: 67 minutes
# on 2 cores (124 samples/s, the machine shared), 97.4 % on its clean test split. Its recipe is
# the ensemble's (its test split, its validation split for the temperature).
defaults:
  - override /randomize: robust
seed: 0
splits:
  train: 24000
  val: 2000
  test: 1000
optim:
  schedule: warmup_cosine
  warmup_epochs: 1
train:
  epochs: 20
  export: outputs/pretrained/robust_s0
