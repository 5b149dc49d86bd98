"""The classifiers: the thesis' network (Table 2.1), VoxNet, a residual 3D CNN, a multi-view 2D CNN,
and PointNet.

Each takes occupancy grids (batch, s, s, s) of any dtype, or, where its `inputs` is "points",
point sets (batch, n, 3: shapes.pointsets), and returns class logits (softmax is in the loss);
`features` returns the penultimate activations, the input of the last dense layer (`logits`),
which open-set scores (model.openset) measure distances on. `ops` are the implementations of the
3D layers (see model.conv).
"""

import math
from collections.abc import Sequence

import jax.numpy as jnp
from flax import nnx

from model.conv import IMPLEMENTATIONS, Ops

XLA = IMPLEMENTATIONS["native"]


def _grids(x) -> jnp.ndarray:
    """(batch, s, s, s) grids as float32 with a channel axis."""
    return jnp.asarray(x, jnp.float32)[..., None]


class Net(nnx.Module):
    """A classifier whose last layer, the dense `logits`, reads its `features`."""

    inputs = "grids"

    def features(self, x):
        raise NotImplementedError

    def __call__(self, x):
        return self.logits(self.features(x))


class ThesisNet(Net):
    """Table 2.1: conv 5^3 x10, pool 3, conv 5^3 x30, pool 2, conv 3^3 x40, dense 180, dense 4.

    All ReLU, SAME padding, convolution stride 1, pooling stride = its size.
    """

    def __init__(self, *, grid: int, num_classes: int,
                 channels: Sequence[int] = (10, 30, 40), kernels: Sequence[int] = (5, 5, 3),
                 pools: Sequence[int] = (3, 2), dense: int = 180,
                 ops: Ops = XLA, rngs: nnx.Rngs):
        if not len(channels) == len(kernels) == len(pools) + 1:
            raise ValueError("thesis: channels and kernels need one more entry than pools")
        widths = [1, *channels]
        self.convs = nnx.List([
            nnx.Conv(widths[i], widths[i + 1], (k, k, k), padding="SAME",
                     conv_general_dilated=ops.conv, rngs=rngs) for i, k in enumerate(kernels)])
        self.pools, self.conv_relu_pool = tuple(pools), ops.conv_relu_pool
        side = grid
        for pool in pools:
            side = math.ceil(side / pool)
        self.hidden = nnx.Linear(side**3 * channels[-1], dense, rngs=rngs)
        self.logits = nnx.Linear(dense, num_classes, rngs=rngs)

    def features(self, x):
        x = _grids(x)
        for conv, pool in zip(self.convs[:-1], self.pools, strict=True):
            x = self.conv_relu_pool(x, conv.kernel[...], conv.bias[...], pool)
        x = nnx.relu(self.convs[-1](x))
        return nnx.relu(self.hidden(x.reshape(x.shape[0], -1)))


class VoxNet(Net):
    """VoxNet (Maturana & Scherer 2015) on an s^3 grid: conv 5^3/2 x32, conv 3^3 x32, pool 2,
    dense 128, with leaky ReLUs (0.1) and dropout as in the paper (0.2, 0.3, 0.4)."""

    def __init__(self, *, grid: int, num_classes: int, filters: int = 32,
                 dense: int = 128, dropout: Sequence[float] = (0.2, 0.3, 0.4),
                 ops: Ops = XLA, rngs: nnx.Rngs):
        self.conv1 = nnx.Conv(1, filters, (5, 5, 5), strides=2, padding="VALID",
                              conv_general_dilated=ops.conv, rngs=rngs)
        self.conv2 = nnx.Conv(filters, filters, (3, 3, 3), padding="VALID",
                              conv_general_dilated=ops.conv, rngs=rngs)
        side = math.ceil(((grid - 5) // 2 + 1 - 2) / 2)  # SAME pooling
        self.drops = nnx.List([nnx.Dropout(rate, rngs=rngs) for rate in dropout])
        self.max_pool = ops.max_pool
        self.hidden = nnx.Linear(side**3 * filters, dense, rngs=rngs)
        self.logits = nnx.Linear(dense, num_classes, rngs=rngs)

    def features(self, x):
        x = self.drops[0](nnx.leaky_relu(self.conv1(_grids(x)), 0.1))
        x = nnx.leaky_relu(self.conv2(x), 0.1)
        x = self.drops[1](self.max_pool(x, 2))
        return self.drops[2](nnx.relu(self.hidden(x.reshape(x.shape[0], -1))))


class ResidualBlock(nnx.Module):
    """Two 3^3 convolutions with batch norm, and a shortcut (a 1^3 projection if shapes differ)."""

    def __init__(self, features_in: int, features: int, stride: int, ops: Ops, rngs: nnx.Rngs):
        def conv3(c_in, c_out, s):
            return nnx.Conv(c_in, c_out, (3, 3, 3), strides=s, padding="SAME", use_bias=False,
                            conv_general_dilated=ops.conv, rngs=rngs)

        self.conv1, self.norm1 = conv3(features_in, features, stride), nnx.BatchNorm(features,
                                                                                     rngs=rngs)
        self.conv2, self.norm2 = conv3(features, features, 1), nnx.BatchNorm(features, rngs=rngs)
        changes_shape = stride != 1 or features_in != features
        self.project = nnx.data(nnx.Conv(features_in, features, (1, 1, 1), strides=stride,
                                         use_bias=False, rngs=rngs) if changes_shape else None)

    def __call__(self, x):
        y = nnx.relu(self.norm1(self.conv1(x)))
        y = self.norm2(self.conv2(y))
        return nnx.relu(y + (x if self.project is None else self.project(x)))


class ResNet3D(Net):
    """A small residual 3D CNN: a 5^3 stem, max-pool 2, residual stages, global average pooling."""

    def __init__(self, *, grid: int, num_classes: int, stem: int = 16,
                 stages: Sequence[int] = (32, 64), dropout: float = 0.2,
                 ops: Ops = XLA, rngs: nnx.Rngs):
        del grid  # global pooling makes the network independent of the grid size
        self.stem = nnx.Conv(1, stem, (5, 5, 5), padding="SAME", use_bias=False,
                             conv_general_dilated=ops.conv, rngs=rngs)
        self.stem_norm = nnx.BatchNorm(stem, rngs=rngs)
        widths = [stem, *stages]
        self.blocks = nnx.List([ResidualBlock(widths[i], widths[i + 1], 2, ops, rngs)
                                for i in range(len(stages))])
        self.drop = nnx.Dropout(dropout, rngs=rngs)
        self.logits = nnx.Linear(widths[-1], num_classes, rngs=rngs)
        self.max_pool = ops.max_pool

    def features(self, x):
        x = nnx.relu(self.stem_norm(self.stem(_grids(x))))
        x = self.max_pool(x, 2)
        for block in self.blocks:
            x = block(x)
        return self.drop(x.mean(axis=(1, 2, 3)))


class MultiViewNet(Net):
    """The grid as three orthogonal stacks of images (the thesis' future work).

    Seen along x, y and z, the grid is three s x s images with s channels each (the slices along
    the viewing axis). One 2D CNN, shared by the views, encodes each; the three codes, in view
    order, go through a dense layer.
    """

    def __init__(self, *, grid: int, num_classes: int,
                 channels: Sequence[int] = (32, 64), dense: int = 128, dropout: float = 0.3,
                 rngs: nnx.Rngs, ops: Ops = XLA):
        del ops  # 2D layers only: XLA's are fast everywhere
        widths = [grid, *channels]
        self.convs = nnx.List([nnx.Conv(widths[i], widths[i + 1], (3, 3), padding="SAME",
                                        rngs=rngs) for i in range(len(channels))])
        side = grid
        for _ in channels:
            side = math.ceil(side / 2)
        self.code = nnx.Linear(side * side * channels[-1], dense, rngs=rngs)
        self.drop = nnx.Dropout(dropout, rngs=rngs)
        self.logits = nnx.Linear(3 * dense, num_classes, rngs=rngs)

    def features(self, x):
        x = jnp.asarray(x, jnp.float32)
        # Each view puts its viewing axis last, as channels: (batch, a, b, s).
        views = jnp.stack([x.transpose(0, 2, 3, 1), x.transpose(0, 1, 3, 2), x], axis=1)
        batch = x.shape[0]
        h = views.reshape(batch * 3, *views.shape[2:])
        for conv in self.convs:
            h = nnx.max_pool(nnx.relu(conv(h)), (2, 2), (2, 2), padding="SAME")
        codes = nnx.relu(self.code(h.reshape(batch * 3, -1))).reshape(batch, -1)
        return self.drop(codes)


class PointNet(Net):
    """PointNet (Qi et al. 2017) without its T-nets: a per-point MLP shared by the points (with
    batch norm), max-pooled over them into one code, and a dense head with dropout.

    The input is in the grids' "up" frame already (shapes.pointsets), so no learned input
    transform is needed; the max-pool makes the logits independent of the points' order.
    `points` is the number of points per shape it is trained and run with.
    """

    inputs = "points"

    def __init__(self, *, grid: int, num_classes: int, points: int = 1024,
                 shared: Sequence[int] = (64, 64, 128, 1024), head: Sequence[int] = (512, 256),
                 dropout: float = 0.3, ops: Ops = XLA, rngs: nnx.Rngs):
        del grid, ops  # dense layers only
        self.points = points
        shared_widths, head_widths = [3, *shared], [shared[-1], *head]
        self.shared = nnx.List([_DenseNorm(shared_widths[i], shared_widths[i + 1], rngs)
                                for i in range(len(shared))])
        self.head = nnx.List([_DenseNorm(head_widths[i], head_widths[i + 1], rngs)
                              for i in range(len(head))])
        self.drop = nnx.Dropout(dropout, rngs=rngs)
        self.logits = nnx.Linear(head_widths[-1], num_classes, rngs=rngs)

    def features(self, x):
        x = jnp.asarray(x, jnp.float32)
        if x.ndim != 3 or x.shape[1:] != (self.points, 3):
            raise ValueError(f"pointnet takes (batch, {self.points}, 3) point sets, "
                             f"got shape {x.shape}")
        for layer in self.shared:
            x = layer(x)
        x = x.max(axis=1)
        for layer in self.head:
            x = layer(x)
        return self.drop(x)


class _DenseNorm(nnx.Module):
    """Dense, batch norm over every axis but the features, ReLU.

    The running statistics decay by 0.9 a step, not Flax's 0.99: with 0.99 they still lean on
    their initial values after the few hundred steps of a short run, and evaluation (which uses
    them) scores far below training."""

    def __init__(self, features_in: int, features: int, rngs: nnx.Rngs):
        self.dense = nnx.Linear(features_in, features, use_bias=False, rngs=rngs)
        self.norm = nnx.BatchNorm(features, momentum=0.9, rngs=rngs)

    def __call__(self, x):
        return nnx.relu(self.norm(self.dense(x)))
