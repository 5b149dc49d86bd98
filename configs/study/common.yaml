# @package _global_
# What every study shares: its jobs in multirun/study/<name>/<the job's overrides>, each resumed
# from its last checkpoint or kept when it finished, so that the same command started again runs
# only the jobs that are missing or failed.
train:
  resume: auto
hydra:
  sweep:
    subdir: ${hydra:job.override_dirname}
  job:
    config:
      override_dirname:
        exclude_keys: [study, data.cache, data.workers]   # where data is kept, not what it is
