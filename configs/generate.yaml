# python -m shapes.generate: the thesis dataset by default (3000/800/300 shapes, 8:8:4:6).
defaults:
  - proportions: thesis
  - primitives: default
  - scanner: kinect
  - voxel: default
  - override hydra/job_logging: disabled
  - _self_

seed: 0
out: outputs/datasets/${now:%Y-%m-%d_%H-%M-%S}
format: voxels      # voxels | points | both (points: {split}_points.npz, before voxelization)
workers: 0          # processes; 0 = one per core. The output does not depend on it.
splits:
  train: 3000
  val: 800
  test: 300
views: [1, 1]       # views merged per shape, drawn from this range (the thesis merges 4-7)
rim:                # floor left around the base, as a real segmentation leaves it
  probability: 0.5
  width: [0.003, 0.015]   # metres

# The dataset folder is the output: Hydra itself writes nothing (dataset.yaml records the config).
hydra:
  run:
    dir: .
  output_subdir: null
