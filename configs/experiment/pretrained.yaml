# @package _global_
# The pretrained checkpoint shipped as `checkpoint=default` (model/pretrained/default):
#   python train.py experiment=pretrained
# The thesis net on the thesis dataset's recipe with eight times the training shapes (24000,
# generated once: about 45 s), 8 epochs, a warm-up and cosine schedule: about 15 minutes on
# 2 cores, 97.7 % test accuracy.
seed: 0
splits:
  train: 24000
optim:
  schedule: warmup_cosine
  warmup_epochs: 1
train:
  epochs: 8
  export: model/pretrained/default
