# PointNet at a size 2 CPU cores train as fast as the thesis net (~220 samples/s; the paper's
# size, model=pointnet, trains at ~28): 512 points, narrower shared layers and head.
defaults:
  - pointnet
  - _self_
points: 512
shared: [64, 128, 256]
head: [128]
