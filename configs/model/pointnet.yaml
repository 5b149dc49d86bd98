# PointNet (Qi et al. 2017) without T-nets, on point sets from the generator's point mode
# (python -m shapes.generate out=DIR format=both).
name: pointnet
points: 1024            # per shape, drawn with replacement from smaller clouds
shared: [64, 64, 128, 1024]
head: [512, 256]
dropout: 0.3
