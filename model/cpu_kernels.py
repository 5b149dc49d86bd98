"""CPU kernels for the 3D layers that XLA runs slowly (cpu_kernels.cc), built on first use.

The first layer of a voxel classifier sees a binary grid that is ~3-5 % full: its forward pass and
kernel gradient visit only the nonzero values. The kernel gradient of the dense layers keeps a
block of it in registers. Max pooling's gradient (select-and-scatter in XLA) is a plain scatter.
The library is compiled with the system's C++ compiler against the XLA FFI headers that jaxlib
ships, once per source, compiler and machine, into $VOXGRASP_CACHE (default ~/.cache/voxgrasp).
`available()` is false where that fails.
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

SOURCE = Path(__file__).with_name("cpu_kernels.cc")
TARGETS = {"sparse_forward": "SparseConvForward",
           "sparse_kernel_gradient": "SparseConvKernelGradient",
           "dense_forward": "DenseConvForward",
           "dense_kernel_gradient": "DenseConvKernelGradient",
           "max_pool_forward": "MaxPool3dForward",
           "max_pool_backward": "MaxPool3dBackward"}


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
def available() -> bool:
    """Whether the kernel is built and registered with XLA (warns once if it cannot be)."""
    try:
        library = ctypes.CDLL(str(build()))
    except OSError as error:
        warnings.warn(f"the CPU convolution kernels are unavailable ({error}); "
                      "falling back to the folded convolution", stacklevel=2)
        return False
    for name, symbol in TARGETS.items():
        jax.ffi.register_ffi_target(f"voxgrasp_{name}",
                                    jax.ffi.pycapsule(getattr(library, symbol)), platform="cpu")
    return True


def _cpu_flags() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor()
    return next((line for line in text.splitlines() if line.startswith("flags")), "")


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
    out = jax.ShapeDtypeStruct(_output_shape(x.shape, kernel.shape, strides, padding),
                               jnp.float32)
    return jax.ffi.ffi_call("voxgrasp_sparse_forward", out)(
        x, kernel, **_attributes(strides, padding))


def sparse_kernel_gradient(x, dy, kernel_shape, strides, padding):
    """The kernel gradient of `sparse_forward`, summed over the batch."""
    return jax.ffi.ffi_call("voxgrasp_sparse_kernel_gradient",
                            jax.ShapeDtypeStruct(kernel_shape, jnp.float32))(
        x, dy, **_attributes(strides, padding))


def dense_forward(x, kernel, padding):
    """A stride-1 3D convolution (NDHWC x DHWIO, float32, explicit padding)."""
    features = kernel.shape[4]
    pad_f = -features % 16
    x = jnp.pad(x, ((0, 0), *padding, (0, 0)))
    kernel = jnp.pad(kernel, ((0, 0),) * 4 + ((0, pad_f),))
    shape = _output_shape(x.shape, kernel.shape, (1, 1, 1), ((0, 0),) * 3)
    out = jax.ffi.ffi_call("voxgrasp_dense_forward",
                           jax.ShapeDtypeStruct(shape, jnp.float32))(x, kernel)
    return out[..., :features]


def dense_kernel_gradient(x, dy, kernel_shape, padding):
    """The kernel gradient of a stride-1 3D convolution, summed over the batch on the CPU."""
    channels, features = kernel_shape[3], kernel_shape[4]
    pad_c, pad_f = -channels % 8, -features % 16
    x = jnp.pad(x, ((0, 0), *padding, (0, pad_c)))
    dy = jnp.pad(dy, ((0, 0), (0, 0), (0, 0), (0, 0), (0, pad_f)))
    padded = (*kernel_shape[:3], channels + pad_c, features + pad_f)
    grad = jax.ffi.ffi_call("voxgrasp_dense_kernel_gradient",
                            jax.ShapeDtypeStruct(padded, jnp.float32))(x, dy)
    return grad[..., :channels, :features]


def max_pool_forward(x, window):
    """Max over non-overlapping windows tiling an NDHWC input; also each maximum's flat index."""
    shape = (x.shape[0], *(n // w for n, w in zip(x.shape[1:4], window, strict=True)), x.shape[4])
    return jax.ffi.ffi_call("voxgrasp_max_pool_forward",
                            (jax.ShapeDtypeStruct(shape, jnp.float32),
                             jax.ShapeDtypeStruct(shape, jnp.int32)))(x)


def max_pool_backward(dy, argmax, input_shape):
    return jax.ffi.ffi_call("voxgrasp_max_pool_backward",
                            jax.ShapeDtypeStruct(input_shape, jnp.float32))(dy, argmax)
