"""Training and inference throughput of a model, compiled steps only, after warm-up.

    python -m benchmarks.throughput model=thesis batch=64 [conv=folded] [steps=10]

The batches are generated partial views (their sparsity matters to the sparse first layer), or
their point sets for a model of points (model=pointnet). The last line is
`train_samples_per_s=X infer_samples_per_s=Y`.

Before it, the roofline: the model's FLOPs per sample (XLA's count of the dense forward pass with
native convolutions; a training step as three forward passes, the usual estimate), the rate the
timed training reaches, and that rate as a fraction of the machine's peak, measured (a large
float32 matrix product, the best dense kernel XLA has here) and nominal (cores x clock x 64: two
AVX-512 FMA units of 16 floats; x 32 on AMD's Zen 4, whose AVX-512 runs in 256-bit halves).
"""

import os
import sys
import time
from pathlib import Path

import hydra
import jax
import numpy as np
from flax import nnx
from omegaconf import DictConfig, OmegaConf

from model import build_model, point_count
from model.inference import predict_step
from model.training import make_optimizer, train_step
from pipeline import checks
from shapes import InputError, run_entry_point
from shapes.dataset import DatasetSpec, generate
from shapes.pointsets import split_point_sets
from shapes.voxelize import VoxelSpec


@hydra.main(version_base="1.3", config_path="../configs", config_name="throughput")
def main(config: DictConfig) -> None:
    try:
        measure(config)
    except InputError as error:
        sys.exit(f"error: {error}")


def measure(config: DictConfig) -> None:
    """Both rates of the configured model, the roofline before them."""
    for name, least in (("batch", 1), ("grid", 1), ("steps", 1), ("warmup", 0)):
        checks.count(name, config[name], least)
    batch = config.batch
    spec = DatasetSpec(seed=0, splits={"train": batch}, voxel=VoxelSpec(size=config.grid))
    count = point_count(config.model)
    split = generate(spec, workers=1, points=count is not None)["train"]
    inputs = split.voxels if count is None else split_point_sets(
        np.concatenate(split.points), np.cumsum([0, *map(len, split.points)]), count, spec.voxel,
        seed=0)
    voxels, labels = jax.device_put(inputs), jax.device_put(split.labels)
    model = build_model(OmegaConf.to_container(config.model), grid=config.grid,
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
    for _ in range(config.warmup):
        train_step(model, optimizer, voxels, labels)
    train = timed(lambda: train_step(model, optimizer, voxels, labels), config.steps)
    model.eval()
    infer = timed(lambda: predict_step(model, voxels), config.steps)
    print(f"model={config.model.name} batch={batch} conv={config.conv} "
          f"fill={np.mean(split.voxels):.3f} devices={jax.device_count()}")
    flops = forward_flops(config, inputs[:1])
    reached, measured, nominal = 3 * flops * train, matmul_peak(), nominal_peak()
    print(f"roofline: {flops / 1e6:.1f} MFLOP per sample forward, {3 * flops / 1e6:.1f} per "
          f"training sample; training reaches {reached / 1e9:.1f} GFLOP/s, "
          f"{reached / measured:.0%} of the measured matmul peak ({measured / 1e9:.0f} GFLOP/s)"
          + (f", {reached / nominal:.0%} of the nominal {nominal / 1e9:.0f}" if nominal else ""))
    print(f"train_samples_per_s={train:.1f} infer_samples_per_s={infer:.1f}")


def forward_flops(config: DictConfig, sample: np.ndarray) -> float:
    """XLA's FLOP count of one sample's forward pass, with native convolutions (the fast CPU
    kernels are custom calls XLA cannot count)."""
    model = build_model(OmegaConf.to_container(config.model), grid=config.grid,
                        num_classes=4, rngs=nnx.Rngs(0), conv="native")
    model.eval()
    graphdef, state = nnx.split(model)
    compiled = jax.jit(lambda s, x: nnx.merge(graphdef, s)(x)).lower(state, sample).compile()
    return float(compiled.cost_analysis()["flops"])


def matmul_peak(size: int = 2048, repeats: int = 10) -> float:
    """FLOP/s of a float32 matrix product on the default device, best of `repeats`."""
    a = jax.device_put(np.random.default_rng(0).random((size, size), np.float32))
    product = jax.jit(lambda x: x @ x)
    jax.block_until_ready(product(a))
    best = np.inf
    for _ in range(repeats):
        started = time.perf_counter()
        jax.block_until_ready(product(a))
        best = min(best, time.perf_counter() - started)
    return 2 * size**3 / best


def nominal_peak() -> float | None:
    """Cores x clock x `float32_flops_per_cycle`, when on a CPU with AVX-512 and a clock in
    /proc/cpuinfo; else None."""
    if jax.default_backend() != "cpu":
        return None
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return None
    clocks = [float(line.split(":")[1]) for line in info.splitlines() if line.startswith("cpu MHz")]
    per_cycle = float32_flops_per_cycle(info)
    if per_cycle is None or not clocks:
        return None
    return len(os.sched_getaffinity(0)) * max(clocks) * 1e6 * per_cycle


def float32_flops_per_cycle(cpuinfo: str) -> int | None:
    """A core's float32 FLOPs a cycle by /proc/cpuinfo, on CPUs with AVX-512: two FMA units of 16
    floats, 64; AMD's Zen 4 (family 25) splits each AVX-512 instruction into 256-bit halves, 32
    (measured here: 93 GFLOP/s a core at ~2.9 GHz). None without AVX-512."""
    if "avx512f" not in cpuinfo:
        return None
    fields = dict(line.split(":", 1) for line in cpuinfo.splitlines() if ":" in line)
    fields = {key.strip(): value.strip() for key, value in fields.items()}
    zen4 = fields.get("vendor_id") == "AuthenticAMD" and fields.get("cpu family") == "25"
    return 32 if zen4 else 64


if __name__ == "__main__":
    run_entry_point(main)
