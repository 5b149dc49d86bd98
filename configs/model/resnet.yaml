# A small residual 3D CNN with batch norm and global average pooling.
name: resnet
stem: 16
stages: [32, 64]
dropout: 0.2
