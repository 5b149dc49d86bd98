# Three orthogonal stacks of images through one shared 2D CNN.
name: multiview
channels: [32, 64]
dense: 128
dropout: 0.3
