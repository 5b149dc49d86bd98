# @package _global_
# The pretrained checkpoint shipped as `checkpoint=default` (model/pretrained/default):
#   python train.py experiment=pretrained
# The thesis net on the thesis dataset's recipe with four times the training shapes (generated
# once, 12000: about 25 s), a cosine schedule; about 15 minutes on 2 cores.
seed: 0
splits:
  train: 12000
optim:
  schedule: warmup_cosine
  warmup_epochs: 1
train:
  epochs: 15
  export: model/pretrained/default
