# @package _global_
# The pretrained checkpoint shipped as `checkpoint=default` (model/pretrained/default):
#   python train.py experiment=pretrained
# The thesis net on the thesis dataset, longer and with a cosine schedule.
seed: 0
optim:
  schedule: warmup_cosine
  warmup_epochs: 1
train:
  epochs: 50
  export: model/pretrained/default
