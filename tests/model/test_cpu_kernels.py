"""The CPU kernels' wrappers refuse, at trace time, what their C++ handlers would misread."""

import re

import jax
import jax.numpy as jnp
import pytest

from model import cpu_kernels
from model.cpu_kernels import KernelPreconditionError

SAME_3 = ((1, 1),) * 3


def _zeros(*shape, dtype=jnp.float32):
    return jnp.zeros(shape, dtype)


@pytest.fixture(scope="module", autouse=True)
def _registered():
    """With the handlers registered, a bad call would reach them if nothing stopped it."""
    cpu_kernels.available()


@pytest.mark.parametrize(("call", "message"), [
    pytest.param(
        lambda: cpu_kernels.sparse_forward(_zeros(1, 4, 4, 4), _zeros(3, 3, 3, 1, 4), (1, 1, 1),
                                           SAME_3),
        "sparse_forward: x.ndim must be 5, got 4", id="sparse_forward-rank"),
    pytest.param(
        lambda: cpu_kernels.sparse_forward(_zeros(1, 4, 4, 4, 2), _zeros(3, 3, 3, 1, 4),
                                           (1, 1, 1), SAME_3),
        "sparse_forward: the kernel's input channels must be x.shape[4] = 2, got 1",
        id="sparse_forward-in-channels"),
    pytest.param(
        lambda: cpu_kernels.sparse_forward(_zeros(1, 4, 4, 4, 1), _zeros(3, 3, 3, 1, 4),
                                           (1, 0, 1), SAME_3),
        "sparse_forward: strides must be 3 positive integers, got (1, 0, 1)",
        id="sparse_forward-zero-stride"),
    pytest.param(
        lambda: cpu_kernels.sparse_kernel_gradient(_zeros(1, 4, 4, 4, 1), _zeros(1, 4, 4, 4, 3),
                                                   (3, 3, 3, 1, 4), (1, 1, 1), SAME_3),
        "sparse_kernel_gradient: dy.shape must be (1, 4, 4, 4, 4), got (1, 4, 4, 4, 3)",
        id="sparse_kernel_gradient-dy-shape"),
    pytest.param(
        lambda: cpu_kernels.dense_forward(_zeros(1, 4, 4, 4, 2, dtype=jnp.float16),
                                          _zeros(3, 3, 3, 2, 16), SAME_3),
        "dense_forward: x.dtype must be float32, got float16", id="dense_forward-dtype"),
    pytest.param(
        lambda: cpu_kernels.dense_forward(_zeros(1, 4, 4, 4, 2), _zeros(3, 3, 3, 3, 16), SAME_3),
        "dense_forward: the kernel's input channels must be x.shape[4] = 2, got 3",
        id="dense_forward-in-channels"),
    pytest.param(
        lambda: cpu_kernels.dense_forward_aligned(_zeros(1, 6, 6, 6, 2), _zeros(3, 3, 3, 2, 17)),
        "dense_forward: kernel.shape[4] must be a multiple of 16, got 17",
        id="dense_forward-features-multiple"),
    pytest.param(
        lambda: cpu_kernels.dense_forward_aligned(_zeros(1, 2, 6, 6, 2), _zeros(3, 3, 3, 2, 16)),
        "dense_forward: x.shape[1:4] must be at least the kernel's (3, 3, 3), got (2, 6, 6)",
        id="dense_forward-input-smaller-than-kernel"),
    pytest.param(
        lambda: cpu_kernels.dense_kernel_gradient_aligned(_zeros(1, 6, 6, 6, 8),
                                                          _zeros(1, 4, 4, 4, 5)),
        "dense_kernel_gradient: dy.shape[4] must be a multiple of 16, got 5",
        id="dense_kernel_gradient-features-multiple"),
    pytest.param(
        lambda: cpu_kernels.dense_kernel_gradient(_zeros(2, 4, 4, 4, 8), _zeros(1, 4, 4, 4, 16),
                                                  SAME_3),
        "dense_kernel_gradient: dy.shape[0] must be x.shape[0] = 2, got 1",
        id="dense_kernel_gradient-batch"),
    pytest.param(
        lambda: cpu_kernels.dense_forward_aligned(_zeros(1, 6, 6, 6, 2),
                                                  _zeros(3, 3, 3, 2, 16, dtype=jnp.uint32),
                                                  bfloat16=True),
        "dense_forward_bf16: x.dtype must be uint32, got float32", id="dense_forward_bf16-dtype"),
    pytest.param(
        lambda: cpu_kernels.dense_kernel_gradient_aligned(
            _zeros(1, 6, 6, 6, 2, dtype=jnp.uint32), _zeros(1, 4, 4, 4, 16, dtype=jnp.uint32),
            bfloat16=True),
        "dense_kernel_gradient_bf16: dy.shape[1:4] must be at most x's (6, 6, 6) (w in pairs), "
        "got (4, 4, 4)", id="dense_kernel_gradient_bf16-width-in-pairs"),
    pytest.param(
        lambda: cpu_kernels.max_pool_forward(_zeros(1, 5, 4, 4, 16), (2, 2, 2)),
        "max_pool_forward: window must be 3 sizes dividing x.shape[1:4] = (5, 4, 4), "
        "got (2, 2, 2)", id="max_pool_forward-window-not-tiling"),
    pytest.param(
        lambda: cpu_kernels.max_pool_forward(_zeros(1, 4, 4, 4, 16, dtype=jnp.int32), (2, 2, 2)),
        "max_pool_forward: x.dtype must be float32, got int32", id="max_pool_forward-dtype"),
    pytest.param(
        lambda: cpu_kernels.max_pool_backward(_zeros(1, 2, 2, 2, 16), _zeros(1, 2, 2, 2, 16),
                                              (1, 4, 4, 4, 16)),
        "max_pool_backward: argmax.dtype must be int32, got float32",
        id="max_pool_backward-argmax-dtype"),
    pytest.param(
        lambda: cpu_kernels.max_pool_backward(_zeros(1, 2, 2, 2, 16),
                                              _zeros(1, 2, 2, 2, 16, dtype=jnp.int32),
                                              (1, 5, 4, 4, 16)),
        "max_pool_backward: input_shape must be dy.shape (1, 2, 2, 2, 16) with its spatial "
        "sizes multiplied by the window, got (1, 5, 4, 4, 16)",
        id="max_pool_backward-input-shape"),
    pytest.param(
        lambda: cpu_kernels.sparse_conv_relu_pool(_zeros(1, 6, 6, 6, 2), _zeros(3, 3, 3, 2, 4),
                                                  _zeros(4), SAME_3, 2),
        "sparse_conv_relu_pool: x.shape[4] must be 1, got 2", id="conv_relu_pool-channels"),
    pytest.param(
        lambda: cpu_kernels.sparse_conv_relu_pool(_zeros(1, 6, 6, 6, 1), _zeros(3, 3, 3, 1, 4),
                                                  _zeros(4), SAME_3, 0),
        "sparse_conv_relu_pool: window must be a positive int, got 0",
        id="conv_relu_pool-window"),
    pytest.param(
        lambda: cpu_kernels.sparse_conv_relu_pool(_zeros(1, 6, 6, 6, 1), _zeros(3, 3, 3, 1, 4),
                                                  _zeros(3), SAME_3, 2),
        "sparse_conv_relu_pool: bias must be float32 of shape (4,), got float32 of shape (3,)",
        id="conv_relu_pool-bias"),
    pytest.param(
        lambda: cpu_kernels.sparse_conv_relu_pool_gradient(
            _zeros(1, 6, 6, 6, 1), _zeros(1, 3, 3, 3, 4, dtype=jnp.int32), _zeros(1, 3, 3, 3, 5),
            (3, 3, 3, 1, 4), SAME_3, 2),
        "sparse_conv_relu_pool_gradient: dy.shape must be (1, 3, 3, 3, 4), got (1, 3, 3, 3, 5)",
        id="conv_relu_pool_gradient-dy-shape"),
])
def test_a_call_that_breaks_a_precondition_is_refused(call, message):
    with pytest.raises(KernelPreconditionError, match=re.escape(message)):
        call()


def test_preconditions_are_checked_at_trace_time():
    """No buffer is made: argmax indices that would overflow an int32 are refused on shapes."""
    grid = jax.ShapeDtypeStruct((2, 1024, 1024, 1024, 1), jnp.float32)
    with pytest.raises(KernelPreconditionError,
                       match=re.escape("max_pool_forward: the element count of x must be below "
                                       "2**31, got 2147483648")):
        jax.eval_shape(lambda x: cpu_kernels.max_pool_forward(x, (2, 2, 2)), grid)
