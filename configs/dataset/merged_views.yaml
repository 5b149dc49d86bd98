# @package _global_
# The thesis dataset with 4-7 partial views merged per shape, as the thesis' training data was.
defaults:
  - thesis
  - _self_
views: [4, 7]
