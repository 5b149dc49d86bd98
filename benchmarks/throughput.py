"""Training and inference throughput of a model, compiled steps only, after warm-up.

    python -m benchmarks.throughput model=thesis batch=64 [conv=folded] [steps=10]

The batches are generated partial views (their sparsity matters to the sparse first layer), or
their point sets for a model of points (model=pointnet). The last line is
`train_samples_per_s=X infer_samples_per_s=Y`.
"""

import time

import hydra
import jax
import numpy as np
from flax import nnx
from omegaconf import DictConfig, OmegaConf

from model import build_model, point_count
from model.inference import predict_step
from model.training import make_optimizer, train_step
from shapes.dataset import DatasetSpec, generate
from shapes.pointsets import split_point_sets
from shapes.voxelize import VoxelSpec


@hydra.main(version_base="1.3", config_path="../configs", config_name="throughput")
def main(config: DictConfig) -> None:
    batch = int(config.batch)
    spec = DatasetSpec(seed=0, splits={"train": batch}, voxel=VoxelSpec(size=int(config.grid)))
    count = point_count(config.model)
    split = generate(spec, workers=1, points=count is not None)["train"]
    inputs = split.voxels if count is None else split_point_sets(
        np.concatenate(split.points), np.cumsum([0, *map(len, split.points)]), count, spec.voxel,
        seed=0)
    voxels, labels = jax.device_put(inputs), jax.device_put(split.labels)
    model = build_model(OmegaConf.to_container(config.model), grid=int(config.grid),
                        num_classes=4, rngs=nnx.Rngs(0), conv=config.conv)
    optimizer = nnx.Optimizer(model, make_optimizer(config.optim, 1000, 10)[0], wrt=nnx.Param)

    def timed(step, count):
        jax.block_until_ready(step())
        started = time.perf_counter()
        for _ in range(count):
            out = step()
        jax.block_until_ready(out)
        return count * batch / (time.perf_counter() - started)

    model.train()
    for _ in range(int(config.warmup)):
        train_step(model, optimizer, voxels, labels)
    train = timed(lambda: train_step(model, optimizer, voxels, labels), int(config.steps))
    model.eval()
    infer = timed(lambda: predict_step(model, voxels), int(config.steps))
    print(f"model={config.model.name} batch={batch} conv={config.conv} "
          f"fill={np.mean(split.voxels):.3f} devices={jax.device_count()}")
    print(f"train_samples_per_s={train:.1f} infer_samples_per_s={infer:.1f}")


if __name__ == "__main__":
    main()
