# @package _global_
# Tiny data, one epoch: for tests.
splits:
  train: 64
  val: 32
  test: 32
train:
  epochs: 1
  batch_size: 16
  eval_batch_size: 16
