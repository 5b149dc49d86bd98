# python train.py -m hydra/launcher=slurm ...: each job of the sweep is a SLURM job (submitit).
# Set the partition (and account, if your cluster needs one) for your cluster, e.g.
#   hydra.launcher.partition=gpu hydra.launcher.gpus_per_node=1
# Jobs share nothing but the file system: the data cache (data.cache) and the sweep folder must
# be on storage that every node sees.
defaults:
  - submitit_slurm

timeout_min: 120
nodes: 1
tasks_per_node: 1
cpus_per_task: 4
mem_gb: 16
partition: null
array_parallelism: 16
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
