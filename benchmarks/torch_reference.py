"""The thesis net (Table 2.1) in PyTorch eager, for comparison with benchmarks.throughput.

    python benchmarks/torch_reference.py [--batch 64] [--steps 10]

PyTorch is not a dependency of voxgrasp: run this with any Python that has torch and numpy.
The last line has the same form as benchmarks.throughput's.
"""

import argparse
import time

import numpy as np
import torch
from torch import nn


def thesis_net() -> nn.Module:
    return nn.Sequential(
        nn.Conv3d(1, 10, 5, padding=2), nn.ReLU(), nn.MaxPool3d(3),
        nn.Conv3d(10, 30, 5, padding=2), nn.ReLU(), nn.MaxPool3d(2),
        nn.Conv3d(30, 40, 3, padding=1), nn.ReLU(), nn.Flatten(),
        nn.Linear(5 * 5 * 5 * 40, 180), nn.ReLU(), nn.Linear(180, 4))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--steps", type=int, default=10)
    args = parser.parse_args()
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    voxels = torch.from_numpy((rng.random((args.batch, 1, 30, 30, 30)) < 0.03).astype(np.float32))
    labels = torch.from_numpy(rng.integers(0, 4, args.batch))
    model = thesis_net()
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    loss_fn = nn.CrossEntropyLoss()

    def train_step():
        optimizer.zero_grad()
        loss = loss_fn(model(voxels), labels)
        loss.backward()
        optimizer.step()

    def timed(step):
        for _ in range(2):
            step()
        started = time.perf_counter()
        for _ in range(args.steps):
            step()
        return args.steps * args.batch / (time.perf_counter() - started)

    train = timed(train_step)
    with torch.no_grad():
        infer = timed(lambda: model(voxels))
    print(f"torch={torch.__version__} threads={torch.get_num_threads()} batch={args.batch}")
    print(f"train_samples_per_s={train:.1f} infer_samples_per_s={infer:.1f}")


if __name__ == "__main__":
    main()
