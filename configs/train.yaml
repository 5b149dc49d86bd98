# python train.py: the thesis network (Table 2.1) on the thesis dataset, Adam and cross-entropy.
defaults:
  - _self_
  - dataset: thesis
  - model: thesis
  - optim: adam
  - experiment: null
  - study: null          # with -m: a named sweep (configs/study/)

seed: 0
conv: auto            # 3D layers: auto (fast kernels on the CPU, XLA's elsewhere) | fast | bf16 | folded | native

data:
  dir: null           # a folder written by shapes.generate; null: the dataset above, cached
  cache: data/cache   # where generated datasets are kept, one folder per content hash
  workers: 0          # generator processes; 0 = one per core

train:
  epochs: 30
  batch_size: 64
  eval_batch_size: 200
  target_accuracy: null   # stop once validation accuracy reaches it
  resume: false           # true: continue the run in hydra.run.dir from its last checkpoint;
                          # auto: that if it has one, nothing if it finished (studies use it)
  export: null            # a folder to copy the best checkpoint and metrics.json to
  log_every: 10           # steps between TensorBoard points
  augment:
    flip: true            # mirror images
    rotate: true          # quarter turns about "up"

hydra:
  run:
    dir: outputs/train/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/train/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
