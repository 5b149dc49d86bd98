# python -m benchmarks.throughput: samples per second of one model's compiled steps.
defaults:
  - model: thesis
  - optim: adam
  - voxel: default
  - override hydra/job_logging: disabled
  - _self_

batch: 64
grid: ${voxel.size}   # the voxelizer's default grid (configs/voxel/default.yaml)
steps: 10      # timed steps
warmup: 2      # untimed steps first (the first compiles)
conv: auto     # auto | fast | bf16 | folded | native

hydra:
  run:
    dir: .
  output_subdir: null
