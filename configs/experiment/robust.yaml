# @package _global_
# A candidate for a more robust checkpoint (a person decides whether to ship it):
#   python train.py experiment=robust
# The thesis net on the open-set recipe (the four classes and `other`, 8:8:4:6:6) with the
# benchmark's effects drawn into training and validation shapes (configs/randomize/robust.yaml),
# 24000/2000/1000 shapes, trained as experiment=pretrained is; the test split stays clean.
defaults:
  - override /proportions: open_set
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
  epochs: 8
  export: outputs/pretrained/robust
