"""Fast 3D convolution and max pooling where XLA's own are slow, and the switch among them.

XLA's native 3D convolution is slow on the CPU. The folded form is exact: it stacks the depth taps
of the input into channels, so each 3D convolution becomes one 2D convolution, for which XLA's CPU
backend is several times faster. The fast form adds CPU kernels (model.cpu_kernels), faster still:
the first layer (a sparse grid) with its ReLU and max pooling as one kernel, the dense layers and
their gradients, and max pooling with a plain scatter for a gradient instead of XLA's
select-and-scatter. The bf16 form is the fast one with the dense layers in bfloat16 (on CPUs
with AVX512-BF16, twice float32's multiply-adds a cycle). Each convolution has
`lax.conv_general_dilated`'s signature, so it plugs into `flax.nnx.Conv(conv_general_dilated=...)`;
each pooling has `max_pool(x, size)`'s; `conv_relu_pool(x, kernel, bias, size)` is the three in a
row.
"""

import functools
from collections.abc import Callable
from dataclasses import dataclass

import jax
from flax import nnx
from jax import lax

from model import cpu_kernels
from shapes import InputError

NDHWC = ("NDHWC", "DHWIO", "NDHWC")


def folded_conv_general_dilated(lhs, rhs, window_strides, padding, lhs_dilation=None,
                                rhs_dilation=None, dimension_numbers=None,
                                feature_group_count=1, precision=None,
                                preferred_element_type=None, out_sharding=None):
    """A 3D convolution computed as a 2D one, the depth taps folded into channels.

    Handles NDHWC inputs with DHWIO kernels, any strides and padding; anything else (dilation,
    feature groups, an output sharding, other ranks or layouts) goes to `lax.conv_general_dilated`.
    """
    if not _is_plain_3d(lhs, rhs, lhs_dilation, rhs_dilation, dimension_numbers,
                        feature_group_count, out_sharding):
        return lax.conv_general_dilated(
            lhs, rhs, window_strides, padding, lhs_dilation=lhs_dilation,
            rhs_dilation=rhs_dilation, dimension_numbers=dimension_numbers,
            feature_group_count=feature_group_count, precision=precision,
            preferred_element_type=preferred_element_type, out_sharding=out_sharding)
    return _folded(lhs, rhs, tuple(window_strides), _pads(lhs, rhs, window_strides, padding),
                   precision, preferred_element_type)


def _folded(lhs, rhs, window_strides, padding, precision=None, preferred_element_type=None):
    batch, depth, _, _, channels = lhs.shape
    taps, kh, kw, _, features = rhs.shape
    (front, back), *plane_padding = padding
    stride = window_strides[0]
    out_depth = (depth + front + back - taps) // stride + 1
    padded = jax.numpy.pad(lhs, ((0, 0), (front, back), (0, 0), (0, 0), (0, 0)))
    # Slice i holds input depth d * stride + i for each output depth d.
    stacked = jax.numpy.stack(
        [padded[:, i:i + stride * (out_depth - 1) + 1:stride] for i in range(taps)], axis=-2)
    planes = stacked.reshape(batch * out_depth, *stacked.shape[2:4], taps * channels)
    kernel = rhs.transpose(1, 2, 0, 3, 4).reshape(kh, kw, taps * channels, features)
    out = lax.conv_general_dilated(planes, kernel, window_strides[1:], plane_padding,
                                   dimension_numbers=("NHWC", "HWIO", "NHWC"),
                                   precision=precision,
                                   preferred_element_type=preferred_element_type)
    return out.reshape(batch, out_depth, *out.shape[1:])


def fast_conv_general_dilated(lhs, rhs, window_strides, padding, lhs_dilation=None,
                              rhs_dilation=None, dimension_numbers=None, feature_group_count=1,
                              precision=None, preferred_element_type=None, out_sharding=None):
    """The folded convolution with CPU kernels for the sparse first layer and for the dense
    layers and their gradients.

    Falls back to the folded form for what it does not handle (see there), for non-float32
    inputs, and where the kernels cannot be built.
    """
    return _kernel_conv(lhs, rhs, window_strides, padding, lhs_dilation, rhs_dilation,
                        dimension_numbers, feature_group_count, precision,
                        preferred_element_type, out_sharding, bfloat16=False)


def bf16_conv_general_dilated(lhs, rhs, window_strides, padding, lhs_dilation=None,
                              rhs_dilation=None, dimension_numbers=None, feature_group_count=1,
                              precision=None, preferred_element_type=None, out_sharding=None):
    """`fast_conv_general_dilated` with the dense layers and their gradients in bfloat16
    (AVX512-BF16): their inputs, kernels and gradients rounded to bfloat16, their sums float32.
    The sparse first layer's inputs are 0 and 1, exact in either; it stays float32."""
    return _kernel_conv(lhs, rhs, window_strides, padding, lhs_dilation, rhs_dilation,
                        dimension_numbers, feature_group_count, precision,
                        preferred_element_type, out_sharding, bfloat16=True)


def _kernel_conv(lhs, rhs, window_strides, padding, lhs_dilation, rhs_dilation,
                 dimension_numbers, feature_group_count, precision, preferred_element_type,
                 out_sharding, bfloat16: bool):
    plain = _is_plain_3d(lhs, rhs, lhs_dilation, rhs_dilation, dimension_numbers,
                         feature_group_count, out_sharding)
    if not (plain and lhs.dtype == rhs.dtype == jax.numpy.float32 and cpu_kernels.available()):
        return folded_conv_general_dilated(
            lhs, rhs, window_strides, padding, lhs_dilation=lhs_dilation,
            rhs_dilation=rhs_dilation, dimension_numbers=dimension_numbers,
            feature_group_count=feature_group_count, precision=precision,
            preferred_element_type=preferred_element_type, out_sharding=out_sharding)
    pads = _pads(lhs, rhs, window_strides, padding)
    return _fast(lhs, rhs, tuple(window_strides), tuple(tuple(p) for p in pads), bfloat16)


@functools.partial(jax.custom_vjp, nondiff_argnums=(2, 3, 4))
def _fast(x, kernel, strides, padding, bfloat16):
    if x.shape[-1] == 1:  # the raw occupancy grid: mostly zeros
        return cpu_kernels.sparse_forward(x, kernel, strides, padding)
    if all(s == 1 for s in strides):
        return cpu_kernels.dense_forward(x, kernel, padding, bfloat16)
    return _folded(x, kernel, strides, padding)


def _fast_forward(x, kernel, strides, padding, bfloat16):
    return _fast(x, kernel, strides, padding, bfloat16), (x, kernel)


def _fast_backward(strides, padding, bfloat16, residuals, dy):
    x, kernel = residuals
    # The input's gradient, a transposed convolution, is dead code (dropped) when x is data.
    transposed = tuple((k - 1 - low, k - 1 - high)
                       for k, (low, high) in zip(kernel.shape[:3], padding, strict=True))
    if all(s == 1 for s in strides) and min(min(p) for p in transposed) >= 0:
        flipped = kernel[::-1, ::-1, ::-1].transpose(0, 1, 2, 4, 3)
        dx = cpu_kernels.dense_forward(dy, flipped, transposed, bfloat16)
    else:
        dx = jax.vjp(lambda v: _folded(v, kernel, strides, padding), x)[1](dy)[0]
    if x.shape[-1] == 1:
        dkernel = cpu_kernels.sparse_kernel_gradient(x, dy, kernel.shape, strides, padding)
    elif all(s == 1 for s in strides):
        dkernel = cpu_kernels.dense_kernel_gradient(x, dy, padding, bfloat16)
    else:
        dkernel = jax.vjp(lambda k: _folded(x, k, strides, padding), kernel)[1](dy)[0]
    return dx, dkernel


_fast.defvjp(_fast_forward, _fast_backward)


def _is_plain_3d(lhs, rhs, lhs_dilation, rhs_dilation, dimension_numbers, feature_group_count,
                 out_sharding) -> bool:
    """NDHWC x DHWIO, no dilation, no feature groups, no output sharding."""
    return (lhs.ndim == 5 and feature_group_count == 1 and out_sharding is None
            and all(d == 1 for d in (lhs_dilation or ()) + (rhs_dilation or ()))
            and lax.conv_dimension_numbers(lhs.shape, rhs.shape, dimension_numbers)
            == lax.conv_dimension_numbers(lhs.shape, rhs.shape, NDHWC))


def _pads(lhs, rhs, window_strides, padding):
    if isinstance(padding, str):
        return lax.padtype_to_pads(lhs.shape[1:4], rhs.shape[:3], window_strides, padding)
    return padding


def xla_max_pool(x, size: int):
    """Max pooling over size^3 windows with stride size, SAME padding (XLA's reduce-window)."""
    return nnx.max_pool(x, (size,) * 3, (size,) * 3, padding="SAME")


def fast_max_pool(x, size: int):
    """`xla_max_pool` with a scatter for a gradient, where the windows tile the input."""
    tiles = x.ndim == 5 and all(n % size == 0 for n in x.shape[1:4])
    if not (tiles and x.dtype == jax.numpy.float32 and cpu_kernels.available()):
        return xla_max_pool(x, size)
    return _fast_max_pool(x, size)


@functools.partial(jax.custom_vjp, nondiff_argnums=(1,))
def _fast_max_pool(x, size):
    return xla_max_pool(x, size)  # without a gradient to take, XLA's is the fastest


def _fast_max_pool_forward(x, size):
    pooled, argmax = cpu_kernels.max_pool_forward(x, (size,) * 3)
    return pooled, (argmax, x.shape)


def _fast_max_pool_backward(size, residuals, dy):
    argmax, shape = residuals
    return (cpu_kernels.max_pool_backward(dy, argmax, shape),)


_fast_max_pool.defvjp(_fast_max_pool_forward, _fast_max_pool_backward)


def composed_conv_relu_pool(conv: Callable, max_pool: Callable) -> Callable:
    """`conv_relu_pool(x, kernel, bias, size)` from a convolution and a max pooling: a stride-1
    SAME convolution, its bias, ReLU, then max pooling over size^3 windows."""
    def conv_relu_pool(x, kernel, bias, size: int):
        return max_pool(nnx.relu(conv(x, kernel, (1, 1, 1), "SAME", dimension_numbers=NDHWC)
                                 + bias), size)
    return conv_relu_pool


_folded_composed = composed_conv_relu_pool(folded_conv_general_dilated, xla_max_pool)


def kernel_conv_relu_pool(conv: Callable) -> Callable:
    """`composed_conv_relu_pool` of `conv` and `fast_max_pool`, one CPU kernel where x has one
    channel (the raw grid): the convolution's full-size output is never stored."""
    composed = composed_conv_relu_pool(conv, fast_max_pool)

    def conv_relu_pool(x, kernel, bias, size: int):
        if not (x.ndim == 5 and x.shape[-1] == 1 and kernel.ndim == 5 and bias.ndim == 1
                and x.dtype == kernel.dtype == bias.dtype == jax.numpy.float32
                and cpu_kernels.available()):
            return composed(x, kernel, bias, size)
        padding = lax.padtype_to_pads(x.shape[1:4], kernel.shape[:3], (1, 1, 1), "SAME")
        return _fused(x, kernel, bias, size, tuple(tuple(p) for p in padding))
    return conv_relu_pool


fast_conv_relu_pool = kernel_conv_relu_pool(fast_conv_general_dilated)
bf16_conv_relu_pool = kernel_conv_relu_pool(bf16_conv_general_dilated)


@functools.partial(jax.custom_vjp, nondiff_argnums=(3, 4))
def _fused(x, kernel, bias, size, padding):
    return cpu_kernels.sparse_conv_relu_pool(x, kernel, bias, padding, size)[0]


def _fused_forward(x, kernel, bias, size, padding):
    pooled, argmax = cpu_kernels.sparse_conv_relu_pool(x, kernel, bias, padding, size)
    return pooled, (x, kernel, bias, argmax)


def _fused_backward(size, padding, residuals, dy):
    x, kernel, bias, argmax = residuals
    dkernel, dbias = cpu_kernels.sparse_conv_relu_pool_gradient(x, argmax, dy, kernel.shape,
                                                                padding, size)
    # The input's gradient, by XLA, is dead code (dropped) when x is data.
    dx = jax.vjp(lambda v: _folded_composed(v, kernel, bias, size), x)[1](dy)[0]
    return dx, dkernel, dbias


_fused.defvjp(_fused_forward, _fused_backward)


@dataclass(frozen=True)
class Ops:
    """The 3D layers' implementations a model is built with."""

    conv: Callable
    max_pool: Callable
    conv_relu_pool: Callable  # (x, kernel, bias, size): see composed_conv_relu_pool


IMPLEMENTATIONS: dict[str, Ops] = {
    "native": Ops(lax.conv_general_dilated, xla_max_pool,
                  composed_conv_relu_pool(lax.conv_general_dilated, xla_max_pool)),
    "folded": Ops(folded_conv_general_dilated, xla_max_pool, _folded_composed),
    "fast": Ops(fast_conv_general_dilated, fast_max_pool, fast_conv_relu_pool),
    "bf16": Ops(bf16_conv_general_dilated, fast_max_pool, bf16_conv_relu_pool),
}


def implementation(name: str = "auto") -> Ops:
    """The 3D layers by name; "auto" is the fast ones on the CPU, XLA's own (cuDNN) elsewhere."""
    if name == "auto":
        name = "fast" if jax.default_backend() == "cpu" else "native"
    if name not in IMPLEMENTATIONS:
        known = ", ".join(["auto", *IMPLEMENTATIONS])
        raise InputError(f"unknown convolution {name!r} (known: {known})")
    if name == "bf16" and jax.default_backend() != "cpu":
        raise InputError(f"conv=bf16 runs CPU kernels, not on {jax.default_backend()}: use "
                         "conv=auto")
    if name == "bf16" and not cpu_kernels.bfloat16_available():
        raise InputError("conv=bf16 needs a CPU with AVX512-BF16 (this one has none): use "
                         "conv=fast")
    return IMPLEMENTATIONS[name]
