# python -m benchmarks.throughput: samples per second of one model's compiled steps.
defaults:
  - model: thesis
  - optim: adam
  - override hydra/job_logging: disabled
  - _self_

batch: 64
grid: 30
steps: 10      # timed steps
warmup: 2      # untimed steps first (the first compiles)
conv: auto     # auto | fast | folded | native

hydra:
  run:
    dir: .
  output_subdir: null
