"""3D convolutions that are fast where XLA's own are slow, with one switch to choose among them.

XLA's native 3D convolution is slow on the CPU. The folded form is exact: it stacks the depth taps
of the input into channels, so each 3D convolution becomes one 2D convolution, for which XLA's CPU
backend is several times faster. Each implementation has `lax.conv_general_dilated`'s signature,
so it plugs into `flax.nnx.Conv(conv_general_dilated=...)`.
"""

from collections.abc import Callable

import jax
from jax import lax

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
    native = (lhs.ndim != 5 or feature_group_count != 1 or out_sharding is not None
              or any(d != 1 for d in (lhs_dilation or ()) + (rhs_dilation or ()))
              or lax.conv_dimension_numbers(lhs.shape, rhs.shape, dimension_numbers)
              != lax.conv_dimension_numbers(lhs.shape, rhs.shape, NDHWC))
    if native:
        return lax.conv_general_dilated(
            lhs, rhs, window_strides, padding, lhs_dilation=lhs_dilation,
            rhs_dilation=rhs_dilation, dimension_numbers=dimension_numbers,
            feature_group_count=feature_group_count, precision=precision,
            preferred_element_type=preferred_element_type, out_sharding=out_sharding)
    batch, depth, _, _, channels = lhs.shape
    taps, kh, kw, _, features = rhs.shape
    if isinstance(padding, str):
        padding = lax.padtype_to_pads(lhs.shape[1:4], rhs.shape[:3], window_strides, padding)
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


IMPLEMENTATIONS: dict[str, Callable] = {
    "native": lax.conv_general_dilated,
    "folded": folded_conv_general_dilated,
}


def conv_implementation(name: str = "auto") -> Callable:
    """The convolution by name; "auto" is folded on the CPU and XLA's own (cuDNN) elsewhere."""
    if name == "auto":
        name = "folded" if jax.default_backend() == "cpu" else "native"
    if name not in IMPLEMENTATIONS:
        known = ", ".join(["auto", *IMPLEMENTATIONS])
        raise InputError(f"unknown convolution {name!r} (known: {known})")
    return IMPLEMENTATIONS[name]
