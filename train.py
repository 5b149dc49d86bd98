"""Hydra entry point: train a classifier, write checkpoints, TensorBoard logs and metrics.json.

    python train.py                                  # the thesis net on the thesis dataset
    python train.py model=voxnet proportions=uniform train.epochs=10
    python train.py experiment=smoke                 # tiny, for tests
    python train.py -m model=thesis,voxnet seed=0,1  # a sweep, one folder per run
"""

import logging
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from model.training import confusion_table, train_and_evaluate
from shapes import InputError

logging.getLogger("jax._src.xla_bridge").setLevel(logging.WARNING)  # "no TPU" notices


@hydra.main(version_base="1.3", config_path="configs", config_name="train")
def main(config: DictConfig) -> float:
    workdir = HydraConfig.get().runtime.output_dir
    try:
        metrics = train_and_evaluate(OmegaConf.to_container(config, resolve=True), workdir)
    except InputError as error:
        sys.exit(f"error: {error}")
    print(f"val accuracy {metrics['val_accuracy']:.4f}  "
          f"test accuracy {metrics['test_accuracy']:.4f}  ({metrics['epochs']} epochs, "
          f"{metrics['wall_s']:.0f} s, {metrics['train_samples_per_s']} samples/s)")
    print(confusion_table(metrics["confusion"]))
    print(f"run folder: {workdir}")
    return metrics["val_accuracy"]


if __name__ == "__main__":
    main()
