"""CPU kernels for the 3D layers that XLA runs slowly (cpu_kernels.cc), built on first use.

The first layer of a voxel classifier sees a binary grid that is ~3-5 % full: its forward pass and
kernel gradient visit only the nonzero values; followed by ReLU and max pooling, the whole block is
one kernel, so that its full-size output never goes to memory. The dense layers' kernels keep a
block of their output, or of their kernel gradient, in registers. Max pooling's gradient
(select-and-scatter in XLA) is a plain scatter.
Where the CPU has AVX512-BF16, the dense kernels also come in bfloat16 (`bfloat16=True`): inputs
rounded to bfloat16 and multiplied in pairs into float32 sums, twice float32's rate.
The library is compiled with the system's C++ compiler against the XLA FFI headers that jaxlib
ships, once per source, compiler and machine, into $VOXGRASP_CACHE (default ~/.cache/voxgrasp).
`available()` is false where that fails.

The C++ handlers check nothing: each wrapper here checks the shapes, dtypes and alignment its
handler relies on right before the call, at trace time, and raises `KernelPreconditionError`.
"""

import ctypes
import functools
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

SOURCE = Path(__file__).with_name("cpu_kernels.cc")
TARGETS = {"sparse_forward": "SparseConvForward",
           "sparse_kernel_gradient": "SparseConvKernelGradient",
           "dense_forward": "DenseConvForward",
           "dense_kernel_gradient": "DenseConvKernelGradient",
           "max_pool_forward": "MaxPool3dForward",
           "max_pool_backward": "MaxPool3dBackward",
           "sparse_conv_relu_pool": "SparseConvReluPool",
           "sparse_conv_relu_pool_gradient": "SparseConvReluPoolGradient"}
BFLOAT16_TARGETS = {"dense_forward_bf16": "DenseConvForwardBf16",
                    "dense_kernel_gradient_bf16": "DenseConvKernelGradientBf16"}


def cache_dir() -> Path:
    return Path(os.environ.get("VOXGRASP_CACHE", Path.home() / ".cache" / "voxgrasp"))


def build() -> Path:
    """Compile the kernel library (if not yet cached) and return its path."""
    compiler = os.environ.get("CXX") or shutil.which("g++") or shutil.which("c++")
    if compiler is None:
        raise OSError("no C++ compiler (g++) found")
    version = subprocess.run([compiler, "--version"], capture_output=True, text=True).stdout
    key = hashlib.sha256(b"\0".join([
        SOURCE.read_bytes(), version.encode(), jax.__version__.encode(),
        platform.machine().encode(), _cpu_flags().encode()])).hexdigest()[:16]
    library = cache_dir() / f"cpu_kernels-{key}.so"
    if not library.exists():
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=library.parent) as scratch:
            built = Path(scratch) / library.name
            command = [compiler, "-O3", "-march=native", "-fopenmp", "-shared", "-fPIC",
                       "-std=c++17", "-isystem", jax.ffi.include_dir(), str(SOURCE), "-o",
                       str(built)]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode:
                raise OSError(f"building {SOURCE.name} failed: {result.stderr.strip()[-2000:]}")
            os.replace(built, library)
    return library


@functools.cache
def registered() -> frozenset[str]:
    """The targets built and registered with XLA: none, with a warning (once), where the build
    fails; the bfloat16 ones only where the compiler targets AVX512-BF16."""
    try:
        library = ctypes.CDLL(str(build()))
    except OSError as error:
        warnings.warn(f"the CPU convolution kernels are unavailable ({error}); "
                      "falling back to the folded convolution", stacklevel=2)
        return frozenset()
    targets = {**TARGETS, **{name: symbol for name, symbol in BFLOAT16_TARGETS.items()
                             if hasattr(library, symbol)}}
    for name, symbol in targets.items():
        jax.ffi.register_ffi_target(f"voxgrasp_{name}",
                                    jax.ffi.pycapsule(getattr(library, symbol)), platform="cpu")
    return frozenset(targets)


def available() -> bool:
    """Whether the kernels are built and registered with XLA."""
    return set(TARGETS) <= registered()


def bfloat16_available() -> bool:
    """Whether the dense kernels' bfloat16 forms are too: built for a CPU with AVX512-BF16."""
    return set(BFLOAT16_TARGETS) <= registered()


def _cpu_flags() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor()
    return next((line for line in text.splitlines() if line.startswith("flags")), "")


class KernelPreconditionError(ValueError):
    """An argument a CPU kernel would misread: the C++ handlers check nothing themselves."""


def _require(condition: bool, target: str, argument: str, expected, actual) -> None:
    if not condition:
        raise KernelPreconditionError(f"{target}: {argument} must be {expected}, got {actual}")


def _check_array(target: str, name: str, array, dtype=jnp.float32) -> None:
    """Every buffer the kernels take is 5D (NDHWC or DHWIO), float32 but for argmax (int32) and
    the bfloat16 pairs (uint32)."""
    _require(array.ndim == 5, target, f"{name}.ndim", 5, array.ndim)
    _require(array.dtype == dtype, target, f"{name}.dtype", jnp.dtype(dtype).name, array.dtype)


def _check_in_channels(target: str, x, kernel_shape) -> None:
    _require(kernel_shape[3] == x.shape[4], target, "the kernel's input channels",
             f"x.shape[4] = {x.shape[4]}", kernel_shape[3])


def _check_multiple(target: str, argument: str, value: int, factor: int) -> None:
    _require(value % factor == 0, target, argument, f"a multiple of {factor}", value)


def _check_int32_indexable(target: str, argument: str, shape) -> None:
    """Max pooling keeps each maximum's flat input index in an int32."""
    size = int(np.prod(shape))
    _require(size < 2**31, target, f"the element count of {argument}", "below 2**31", size)


def _check_sparse_geometry(target: str, x, kernel_shape, strides, padding) -> tuple:
    """The output shape of the sparse convolution; strides, padding and kernel must fit x."""
    _require(len(kernel_shape) == 5, target, "the kernel's rank", 5, len(kernel_shape))
    _check_in_channels(target, x, kernel_shape)
    _require(len(strides) == 3 and all(s >= 1 for s in strides), target, "strides",
             "3 positive integers", tuple(strides))
    _require(len(padding) == 3 and all(len(pair) == 2 for pair in padding), target, "padding",
             "3 (low, high) pairs", tuple(padding))
    shape = _output_shape(x.shape, kernel_shape, strides, padding)
    _require(all(n >= 1 for n in shape[1:4]), target, "the output's spatial shape", "positive",
             shape[1:4])
    return shape


def _attributes(strides, padding) -> dict:
    return {name: np.int64(value) for name, value in
            zip(("sd", "sh", "sw", "pd", "ph", "pw"),
                (*strides, *(low for low, _ in padding)), strict=True)}


def _output_shape(shape, kernel_shape, strides, padding) -> tuple:
    spatial = [(n + low + high - k) // s + 1 for n, k, s, (low, high) in
               zip(shape[1:4], kernel_shape[:3], strides, padding, strict=True)]
    return (shape[0], *spatial, kernel_shape[4])


def sparse_forward(x, kernel, strides, padding):
    """A 3D convolution (NDHWC x DHWIO, float32, explicit padding) that skips zero inputs."""
    _check_array("sparse_forward", "x", x)
    _check_array("sparse_forward", "kernel", kernel)
    shape = _check_sparse_geometry("sparse_forward", x, kernel.shape, strides, padding)
    return jax.ffi.ffi_call("voxgrasp_sparse_forward", jax.ShapeDtypeStruct(shape, jnp.float32))(
        x, kernel, **_attributes(strides, padding))


def sparse_kernel_gradient(x, dy, kernel_shape, strides, padding):
    """The kernel gradient of `sparse_forward`, summed over the batch."""
    _check_array("sparse_kernel_gradient", "x", x)
    _check_array("sparse_kernel_gradient", "dy", dy)
    shape = _check_sparse_geometry("sparse_kernel_gradient", x, kernel_shape, strides, padding)
    _require(dy.shape == shape, "sparse_kernel_gradient", "dy.shape", shape, dy.shape)
    return jax.ffi.ffi_call("voxgrasp_sparse_kernel_gradient",
                            jax.ShapeDtypeStruct(tuple(kernel_shape), jnp.float32))(
        x, dy, **_attributes(strides, padding))


def dense_forward(x, kernel, padding, bfloat16: bool = False):
    """A stride-1 3D convolution (NDHWC x DHWIO, float32, explicit non-negative padding).

    With `bfloat16` (where `bfloat16_available()`), x and the kernel are rounded to bfloat16 and
    multiplied in pairs of input channels, their sums float32.
    """
    features = kernel.shape[4]
    x = jnp.pad(x, ((0, 0), *padding, (0, 0)))
    kernel = jnp.pad(kernel, ((0, 0),) * 4 + ((0, -features % 16),))
    if bfloat16:
        odd = ((0, 0),) * 4 + ((0, x.shape[4] % 2),)  # a zero channel makes the pairs whole
        x, kernel = jnp.pad(x, odd), jnp.pad(kernel, (*odd[1:], (0, 0)))
        taps, channels, padded = kernel.shape[:3], kernel.shape[3], kernel.shape[4]
        pairs = kernel.reshape(*taps, channels // 2, 2, padded).transpose(0, 1, 2, 3, 5, 4)
        x_pairs = x.reshape(*x.shape[:4], -1, 2)
        return dense_forward_aligned(_bfloat16_pairs(x_pairs), _bfloat16_pairs(pairs),
                                     bfloat16=True)[..., :features]
    return dense_forward_aligned(x, kernel)[..., :features]


def _bfloat16_pairs(a):
    """a (..., 2) rounded to bfloat16, each pair packed in a uint32 (...): the first in the low
    half, as vdpbf16ps pairs them."""
    return lax.bitcast_convert_type(a.astype(jnp.bfloat16), jnp.uint32)


def dense_forward_aligned(x, kernel, bfloat16: bool = False):
    """`dense_forward` without padding: x padded spatially, kernel.shape[4] a multiple of 16.

    With `bfloat16`, both are in bfloat16 pairs (uint32): x (B, D, H, W, C / 2) and the kernel
    (kd, kh, kw, C / 2, F) pair neighbouring input channels.
    """
    target, dtype = ("dense_forward_bf16", jnp.uint32) if bfloat16 else ("dense_forward",
                                                                          jnp.float32)
    _check_array(target, "x", x, dtype)
    _check_array(target, "kernel", kernel, dtype)
    _check_in_channels(target, x, kernel.shape)
    _check_multiple(target, "kernel.shape[4]", kernel.shape[4], 16)
    _require(all(n >= k for n, k in zip(x.shape[1:4], kernel.shape[:3], strict=True)),
             target, "x.shape[1:4]", f"at least the kernel's {kernel.shape[:3]}", x.shape[1:4])
    shape = _output_shape(x.shape, kernel.shape, (1, 1, 1), ((0, 0),) * 3)
    return jax.ffi.ffi_call(f"voxgrasp_{target}",
                            jax.ShapeDtypeStruct(shape, jnp.float32))(x, kernel)


def dense_kernel_gradient(x, dy, padding, bfloat16: bool = False):
    """The kernel gradient of a stride-1 3D convolution, summed over the batch on the CPU.

    With `bfloat16`, x and dy are rounded to bfloat16 and multiplied in pairs of neighbouring
    voxels along w, their sums float32.
    """
    features = dy.shape[4]
    x = jnp.pad(x, ((0, 0), *padding, (0, 0)))
    dy = jnp.pad(dy, ((0, 0),) * 4 + ((0, -features % 16),))
    if bfloat16:
        # dy's voxels pair up along w with a zero voxel after an odd count; x pairs each voxel
        # with the next one, so it takes one more zero voxel (two after an odd count).
        odd = dy.shape[3] % 2
        x = jnp.pad(x, ((0, 0),) * 3 + ((0, 1 + odd), (0, 0)))
        x_pairs = jnp.stack([x[:, :, :, :-1], x[:, :, :, 1:]], -1)
        dy = jnp.pad(dy, ((0, 0),) * 3 + ((0, odd), (0, 0)))
        batch, depth, height, width, channels = dy.shape
        dy_pairs = dy.reshape(batch, depth, height, width // 2, 2, channels).transpose(
            0, 1, 2, 3, 5, 4)
        return dense_kernel_gradient_aligned(_bfloat16_pairs(x_pairs), _bfloat16_pairs(dy_pairs),
                                             bfloat16=True)[..., :features]
    return dense_kernel_gradient_aligned(x, dy)[..., :features]


def dense_kernel_gradient_aligned(x, dy, bfloat16: bool = False):
    """`dense_kernel_gradient` without padding: dy.shape[4] a multiple of 16.

    x is padded spatially already: the kernel's taps are x's spatial shape less dy's, plus 1.
    With `bfloat16`, both are in bfloat16 pairs (uint32): x (B, D, H, W, C) pairs each voxel with
    the next along w, dy (B, D', H', W' / 2, F) the voxels 2m and 2m + 1.
    """
    target, dtype, pack = (("dense_kernel_gradient_bf16", jnp.uint32, 2) if bfloat16 else
                           ("dense_kernel_gradient", jnp.float32, 1))
    _check_array(target, "x", x, dtype)
    _check_array(target, "dy", dy, dtype)
    _require(dy.shape[0] == x.shape[0], target, "dy.shape[0]", f"x.shape[0] = {x.shape[0]}",
             dy.shape[0])
    _check_multiple(target, "dy.shape[4]", dy.shape[4], 16)
    taps = (x.shape[1] - dy.shape[1] + 1, x.shape[2] - dy.shape[2] + 1,
            x.shape[3] - pack * dy.shape[3] + 1)
    _require(all(k >= 1 for k in taps), target, "dy.shape[1:4]",
             f"at most x's {x.shape[1:4]}" + (" (w in pairs)" if bfloat16 else ""),
             dy.shape[1:4])
    return jax.ffi.ffi_call(f"voxgrasp_{target}",
                            jax.ShapeDtypeStruct((*taps, x.shape[4], dy.shape[4]), jnp.float32))(
        x, dy)


def max_pool_forward(x, window):
    """Max over non-overlapping windows tiling an NDHWC input; also each maximum's flat index."""
    _check_array("max_pool_forward", "x", x)
    _require(len(window) == 3 and all(w >= 1 and n % w == 0 for n, w in
                                      zip(x.shape[1:4], window, strict=True)),
             "max_pool_forward", "window", f"3 sizes dividing x.shape[1:4] = {x.shape[1:4]}",
             tuple(window))
    _check_int32_indexable("max_pool_forward", "x", x.shape)
    shape = (x.shape[0], *(n // w for n, w in zip(x.shape[1:4], window, strict=True)), x.shape[4])
    return jax.ffi.ffi_call("voxgrasp_max_pool_forward",
                            (jax.ShapeDtypeStruct(shape, jnp.float32),
                             jax.ShapeDtypeStruct(shape, jnp.int32)))(x)


def max_pool_backward(dy, argmax, input_shape):
    """The gradient of `max_pool_forward`: each dy value goes to its window's maximum."""
    _check_array("max_pool_backward", "dy", dy)
    _check_array("max_pool_backward", "argmax", argmax, jnp.int32)
    _require(argmax.shape == dy.shape, "max_pool_backward", "argmax.shape", dy.shape,
             argmax.shape)
    input_shape = tuple(input_shape)
    _require(len(input_shape) == 5 and input_shape[0] == dy.shape[0]
             and input_shape[4] == dy.shape[4]
             and all(m >= 1 and n % m == 0
                     for n, m in zip(input_shape[1:4], dy.shape[1:4], strict=True)),
             "max_pool_backward", "input_shape",
             f"dy.shape {dy.shape} with its spatial sizes multiplied by the window", input_shape)
    _check_int32_indexable("max_pool_backward", "input_shape", input_shape)
    return jax.ffi.ffi_call("voxgrasp_max_pool_backward",
                            jax.ShapeDtypeStruct(input_shape, jnp.float32))(dy, argmax)


def _check_conv_relu_pool(target: str, x, kernel_shape, padding, window) -> tuple:
    """The convolution's and the pooled output's shapes: x one-channel, the convolution stride 1,
    the pooling XLA's SAME over `window`^3 windows with stride `window`."""
    _require(x.shape[4] == 1, target, "x.shape[4]", 1, x.shape[4])
    conv = _check_sparse_geometry(target, x, kernel_shape, (1, 1, 1), padding)
    _require(isinstance(window, int) and window >= 1, target, "window", "a positive int", window)
    _check_int32_indexable(target, "the convolution's output", conv)
    return conv, (conv[0], *(-(-n // window) for n in conv[1:4]), conv[4])


def _pool_attributes(padding, conv, window) -> dict:
    pooling = lax.padtype_to_pads(conv[1:4], (window,) * 3, (window,) * 3, "SAME")
    values = (*(low for low, _ in padding), *conv[1:4], window, *(low for low, _ in pooling))
    return {name: np.int64(value) for name, value in
            zip(("pd", "ph", "pw", "od", "oh", "ow", "window", "ld", "lh", "lw"), values,
                strict=True)}


def sparse_conv_relu_pool(x, kernel, bias, padding, window):
    """max_pool(relu(conv(x, kernel) + bias), window) of a one-channel grid (convolution stride
    1 with explicit padding, NDHWC x DHWIO, float32; pooling SAME, stride `window`) and each
    window's first maximum as a flat index into the convolution's output, or -1 where the pooled
    value is 0 (ReLU passes no gradient)."""
    for name, array in (("x", x), ("kernel", kernel)):
        _check_array("sparse_conv_relu_pool", name, array)
    _require(bias.shape == (kernel.shape[4],) and bias.dtype == jnp.float32,
             "sparse_conv_relu_pool", "bias", f"float32 of shape ({kernel.shape[4]},)",
             f"{bias.dtype} of shape {bias.shape}")
    conv, shape = _check_conv_relu_pool("sparse_conv_relu_pool", x, kernel.shape, padding,
                                        window)
    return jax.ffi.ffi_call("voxgrasp_sparse_conv_relu_pool",
                            (jax.ShapeDtypeStruct(shape, jnp.float32),
                             jax.ShapeDtypeStruct(shape, jnp.int32)))(
        x, kernel, bias, **_pool_attributes(padding, conv, window))


def sparse_conv_relu_pool_gradient(x, argmax, dy, kernel_shape, padding, window):
    """The kernel's and the bias' gradients of `sparse_conv_relu_pool`, summed over the batch."""
    _check_array("sparse_conv_relu_pool_gradient", "x", x)
    _check_array("sparse_conv_relu_pool_gradient", "dy", dy)
    _check_array("sparse_conv_relu_pool_gradient", "argmax", argmax, jnp.int32)
    conv, shape = _check_conv_relu_pool("sparse_conv_relu_pool_gradient", x, kernel_shape,
                                        padding, window)
    for name, array in (("dy", dy), ("argmax", argmax)):
        _require(array.shape == shape, "sparse_conv_relu_pool_gradient", f"{name}.shape", shape,
                 array.shape)
    return jax.ffi.ffi_call("voxgrasp_sparse_conv_relu_pool_gradient",
                            (jax.ShapeDtypeStruct(tuple(kernel_shape), jnp.float32),
                             jax.ShapeDtypeStruct((kernel_shape[4],), jnp.float32)))(
        x, argmax, dy, **_pool_attributes(padding, conv, window))
