# VoxNet (Maturana & Scherer 2015), on a 30^3 grid.
name: voxnet
filters: 32
dense: 128
dropout: [0.2, 0.3, 0.4]
