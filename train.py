"""Hydra entry point: train a classifier, write checkpoints, TensorBoard logs and metrics.json.

    python train.py                                  # the thesis net on the thesis dataset
    python train.py model=voxnet proportions=uniform train.epochs=10
    python train.py experiment=smoke                 # tiny, for tests
    python train.py -m model=thesis,voxnet seed=0,1  # a sweep, one folder per run
    python train.py -m study=architectures hydra/launcher=joblib   # jobs side by side
    python train.py -m study=proportions hydra/launcher=slurm      # jobs on a SLURM cluster

JAX is imported inside `main`, after the job has been given its share of the cores: a launcher
that runs jobs side by side (joblib) starts fresh worker processes that must not each take every
core.
"""

import logging
import os
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from shapes import InputError, run_entry_point

logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)  # "no TPU" notices

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def share_cores(launcher) -> int | None:
    """With the joblib launcher, cap this job's threads (OpenMP, BLAS, XLA) to the cores divided
    by the jobs running at once; returns the cap, or None for other launchers. A variable the
    user set is kept."""
    if "Joblib" not in str(launcher.get("_target_", "")):
        return None
    cores = os.cpu_count() or 1
    jobs = int(launcher.get("n_jobs") or -1)
    jobs = cores + 1 + jobs if jobs < 0 else jobs  # joblib: -1 = every core, -2 = all but one
    threads = max(1, cores // max(1, jobs))
    if "jax" in sys.modules:
        logging.warning("JAX was imported before the job's threads were capped")
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, str(threads))
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen"
                               f"=false intra_op_parallelism_threads={threads}").strip()
    return threads


@hydra.main(version_base="1.3", config_path="configs", config_name="train")
def main(config: DictConfig) -> float:
    hydra_config = HydraConfig.get()
    threads = share_cores(hydra_config.launcher)
    from model.metrics import confusion_table
    from model.training import train_and_evaluate

    workdir = hydra_config.runtime.output_dir
    if threads:
        print(f"job {hydra_config.job.num}: {threads} thread(s)")
        if config.data.workers == 0:
            # A joblib worker cannot spawn the generator's pool: its start method is loky's.
            config.data.workers = 1
    try:
        metrics = train_and_evaluate(OmegaConf.to_container(config, resolve=True), workdir)
    except InputError as error:
        logging.getLogger("train").error("error: %s", error)  # into the job's train.log too
        sys.exit(f"error: {error}")
    print(f"val accuracy {metrics['val_accuracy']:.4f}  "
          f"test accuracy {metrics['test_accuracy']:.4f}  ({metrics['epochs']} epochs, "
          f"{metrics['wall_s']:.0f} s, {metrics['train_samples_per_s']} samples/s)")
    print(confusion_table(metrics["confusion"], metrics["classes"]))
    print(f"run folder: {workdir}")
    return metrics["val_accuracy"]


if __name__ == "__main__":
    run_entry_point(main)
