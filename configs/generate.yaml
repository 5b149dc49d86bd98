# python -m shapes.generate: the thesis dataset by default (3000/800/300 shapes, 8:8:4:6).
defaults:
  - dataset: thesis
  - override hydra/job_logging: disabled
  - _self_

seed: 0
out: outputs/datasets/${now:%Y-%m-%d_%H-%M-%S}
format: voxels      # voxels | points | both (points: {split}_points.npz, before voxelization)
workers: 0          # processes; 0 = one per core. The output does not depend on it.

# The dataset folder is the output: Hydra itself writes nothing (dataset.yaml records the config).
hydra:
  run:
    dir: .
  output_subdir: null
