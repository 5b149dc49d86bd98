import re
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax import lax

from model import cpu_kernels
from model.conv import (
    NDHWC,
    bf16_conv_general_dilated,
    fast_conv_general_dilated,
    fast_conv_relu_pool,
    fast_max_pool,
    folded_conv_general_dilated,
    implementation,
    xla_max_pool,
)
from shapes import InputError


def _both(x, w, strides, padding, implementation):
    def native(x, w):
        return lax.conv_general_dilated(x, w, strides, padding, dimension_numbers=NDHWC)

    def other(x, w):
        return implementation(x, w, strides, padding, dimension_numbers=NDHWC)

    return native, other


@pytest.mark.parametrize("implementation", [folded_conv_general_dilated,
                                            fast_conv_general_dilated], ids=["folded", "fast"])
@pytest.mark.parametrize(("shape", "kernel", "strides", "padding"), [
    ((2, 12, 12, 12, 1), (5, 5, 5, 1, 4), (1, 1, 1), "SAME"),
    ((2, 10, 9, 8, 3), (3, 3, 3, 3, 5), (1, 1, 1), "SAME"),
    ((2, 13, 13, 13, 2), (5, 5, 5, 2, 3), (2, 2, 2), "VALID"),
    ((1, 9, 10, 11, 2), (3, 5, 3, 2, 2), (2, 1, 1), ((1, 2), (2, 2), (0, 1))),
    ((3, 13, 13, 13, 1), (5, 5, 5, 1, 6), (2, 2, 2), "VALID"),
    ((2, 8, 8, 8, 11), (3, 3, 3, 11, 17), (1, 1, 1), ((0, 2), (1, 1), (2, 0))),
])
def test_equals_native_forward_and_gradients(shape, kernel, strides, padding, implementation):
    rng = np.random.default_rng(0)
    x = jnp.asarray(rng.random(shape) < 0.3, dtype=jnp.float32) * rng.normal(size=shape)
    w = jnp.asarray(rng.normal(size=kernel), dtype=jnp.float32)
    native, other = _both(x, w, strides, padding, implementation)
    expected, actual = native(x, w), jax.jit(other)(x, w)
    assert actual.shape == expected.shape
    np.testing.assert_allclose(actual, expected, rtol=1e-5, atol=1e-5)
    cotangent = jnp.asarray(rng.normal(size=expected.shape), dtype=jnp.float32)
    for got, want in zip(jax.jit(lambda x, w, c: jax.vjp(other, x, w)[1](c))(x, w, cotangent),
                         jax.vjp(native, x, w)[1](cotangent), strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)


def test_unsupported_convolutions_go_to_xla():
    x = jnp.ones((1, 6, 6, 6, 4))
    w = jnp.ones((3, 3, 3, 2, 4))
    grouped = folded_conv_general_dilated(x, w, (1, 1, 1), "SAME", dimension_numbers=NDHWC,
                                          feature_group_count=2)
    expected = lax.conv_general_dilated(x, w, (1, 1, 1), "SAME", dimension_numbers=NDHWC,
                                        feature_group_count=2)
    np.testing.assert_array_equal(grouped, expected)


def test_the_cpu_kernels_build_here():
    assert cpu_kernels.available()


def test_auto_picks_the_fast_one_on_the_cpu_and_unknown_names_are_named():
    assert jax.default_backend() == "cpu"
    assert implementation("auto").conv is fast_conv_general_dilated
    with pytest.raises(InputError, match="unknown convolution 'winograd'"):
        implementation("winograd")


def test_the_fast_form_runs_the_sparse_kernel_on_one_channel_and_the_dense_ones_on_more():
    def targets(shape, kernel):
        x, w = jnp.zeros(shape), jnp.zeros(kernel)
        jaxpr = jax.make_jaxpr(jax.grad(lambda w: fast_conv_general_dilated(
            x, w, (1, 1, 1), "SAME", dimension_numbers=NDHWC).sum()))(w)
        return set(re.findall(r"voxgrasp_\w+", str(jaxpr)))

    assert {"voxgrasp_sparse_forward", "voxgrasp_sparse_kernel_gradient"} <= targets(
        (2, 8, 8, 8, 1), (3, 3, 3, 1, 4))
    assert targets((2, 8, 8, 8, 4), (3, 3, 3, 4, 16)) == {"voxgrasp_dense_forward",
                                                          "voxgrasp_dense_kernel_gradient"}


needs_bfloat16 = pytest.mark.skipif(not cpu_kernels.bfloat16_available(),
                                    reason="this CPU has no AVX512-BF16: no bf16 kernels")


def _relative_errors(actual, expected):
    scale = np.abs(np.asarray(expected)).max()
    return np.abs(np.asarray(actual) - np.asarray(expected)).max() / scale


@needs_bfloat16
@pytest.mark.parametrize(("shape", "kernel", "padding"), [
    ((2, 10, 10, 10, 10), (5, 5, 5, 10, 30), "SAME"),   # the thesis net's second layer
    ((2, 7, 6, 5, 3), (3, 3, 3, 3, 5), "SAME"),         # odd channels and widths: zero pairs
    ((2, 8, 8, 9, 11), (3, 3, 3, 11, 17), ((0, 2), (1, 1), (2, 0))),
])
def test_bf16_is_native_to_bfloat16_rounding_forward_and_gradients(shape, kernel, padding):
    """Inputs rounded to 8 bits of mantissa (2**-9 relative): the sums are within 1 % of the
    largest output, and not float32's (to 1e-5) either."""
    rng = np.random.default_rng(6)
    x = jnp.asarray(rng.normal(size=shape), dtype=jnp.float32)
    w = jnp.asarray(rng.normal(size=kernel), dtype=jnp.float32)
    native, other = _both(x, w, (1, 1, 1), padding, bf16_conv_general_dilated)
    expected, actual = native(x, w), jax.jit(other)(x, w)
    cotangent = jnp.asarray(rng.normal(size=expected.shape), dtype=jnp.float32)
    gradients = jax.jit(lambda x, w, c: jax.vjp(other, x, w)[1](c))(x, w, cotangent)
    for got, want in zip((actual, *gradients),
                         (expected, *jax.vjp(native, x, w)[1](cotangent)), strict=True):
        assert got.shape == want.shape
        assert 1e-5 < _relative_errors(got, want) < 0.01


@needs_bfloat16
def test_bf16_runs_its_kernels_on_the_dense_layers_and_the_float32_one_on_the_raw_grid():
    def targets(shape, kernel):
        x, w, b = jnp.zeros(shape), jnp.zeros(kernel), jnp.zeros(kernel[-1])
        layer = implementation("bf16").conv_relu_pool
        jaxpr = jax.make_jaxpr(jax.grad(lambda w, b: layer(x, w, b, 2).sum(), (0, 1)))(w, b)
        return set(re.findall(r"voxgrasp_\w+", str(jaxpr)))

    assert targets((2, 8, 8, 8, 1), (3, 3, 3, 1, 4)) == {
        "voxgrasp_sparse_conv_relu_pool", "voxgrasp_sparse_conv_relu_pool_gradient"}
    assert {"voxgrasp_dense_forward_bf16", "voxgrasp_dense_kernel_gradient_bf16"} <= targets(
        (2, 8, 8, 8, 4), (3, 3, 3, 4, 16))


def test_bf16_on_a_cpu_without_avx512_bf16_is_refused_by_name(monkeypatch):
    monkeypatch.setattr(cpu_kernels, "bfloat16_available", lambda: False)
    with pytest.raises(InputError, match=re.escape(
            "conv=bf16 needs a CPU with AVX512-BF16 (this one has none): use conv=fast")):
        implementation("bf16")


def test_fast_gradients_are_bitwise_repeatable():
    """Kernel gradients are summed in a fixed order, whatever the threads did."""
    rng = np.random.default_rng(1)
    for shape, kernel in (((16, 12, 12, 12, 1), (5, 5, 5, 1, 10)),
                          ((16, 6, 6, 6, 10), (5, 5, 5, 10, 30))):
        x = jnp.asarray(rng.random(shape) < 0.2, dtype=jnp.float32)
        w = jnp.asarray(rng.normal(size=kernel), dtype=jnp.float32)

        def loss(w, x=x):
            out = fast_conv_general_dilated(x, w, (1, 1, 1), "SAME", dimension_numbers=NDHWC)
            return (out**2).sum()

        grad = jax.jit(jax.grad(loss))
        first = np.asarray(grad(w))
        for _ in range(5):
            np.testing.assert_array_equal(np.asarray(grad(w)), first)


@pytest.fixture
def no_compiler(monkeypatch, tmp_path):
    """No C++ compiler and an empty kernel cache; afterwards the kernels are built (found) again."""
    monkeypatch.setenv("CXX", str(tmp_path / "no-such-g++"))
    monkeypatch.setenv("VOXGRASP_CACHE", str(tmp_path / "cache"))
    cpu_kernels.registered.cache_clear()
    yield
    cpu_kernels.registered.cache_clear()


def _conv_then_pool(ops, strides):
    def layer(x, w):
        return ops.max_pool(ops.conv(x, w, strides, "SAME", dimension_numbers=NDHWC), 2)
    return layer


def _output_and_gradients(layer):
    def run(x, w, cotangent):
        out, layer_vjp = jax.vjp(layer, x, w)
        return out, *layer_vjp(cotangent)
    return run


@pytest.mark.parametrize(("shape", "kernel", "strides"), [
    ((2, 8, 8, 8, 1), (3, 3, 3, 1, 4), (1, 1, 1)),
    ((1, 8, 6, 8, 3), (3, 3, 3, 3, 5), (2, 1, 1)),
])
def test_without_a_compiler_auto_falls_back_to_folded_and_xla_pooling(no_compiler, shape,
                                                                      kernel, strides):
    rng = np.random.default_rng(2)
    x = jnp.asarray(rng.normal(size=shape), dtype=jnp.float32)
    w = jnp.asarray(rng.normal(size=kernel), dtype=jnp.float32)
    fallback = _output_and_gradients(_conv_then_pool(implementation("auto"), strides))
    native_layer = _conv_then_pool(implementation("native"), strides)
    cotangent = jnp.asarray(rng.normal(size=jax.eval_shape(native_layer, x, w).shape),
                            dtype=jnp.float32)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert not cpu_kernels.available()
        assert not cpu_kernels.available()
        jaxpr = str(jax.make_jaxpr(fallback)(x, w, cotangent))
        actual = jax.jit(fallback)(x, w, cotangent)
    unavailable = [w for w in caught if "kernels are unavailable" in str(w.message)]
    assert len(unavailable) == 1
    assert "falling back to the folded convolution" in str(unavailable[0].message)
    assert "voxgrasp" not in jaxpr
    expected = jax.jit(_output_and_gradients(native_layer))(x, w, cotangent)
    for got, want in zip(actual, expected, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)


def _pool_value_and_vjp(pool, x, size, weights):
    pooled, pool_vjp = jax.vjp(lambda x: pool(x, size), x)
    return pooled, pool_vjp(weights)[0]


@pytest.mark.parametrize(("shape", "size"), [
    ((1, 4, 4, 4, 16), 2),
    ((3, 6, 4, 8, 32), 2),
    ((3, 9, 3, 6, 16), 3),
    ((1, 3, 9, 15, 32), 3),
])
def test_fast_max_pool_gradient_equals_xla(shape, size):
    """The gradient of sum(pool(x) * weights), on an input without ties: distinct values."""
    rng = np.random.default_rng(3)
    x = jnp.asarray(rng.permutation(np.prod(shape)).reshape(shape), dtype=jnp.float32)
    weights = jnp.asarray(rng.normal(size=xla_max_pool(x, size).shape), dtype=jnp.float32)
    assert "voxgrasp_max_pool_backward" in str(
        jax.make_jaxpr(lambda x: _pool_value_and_vjp(fast_max_pool, x, size, weights))(x))
    for got, want in zip(_pool_value_and_vjp(fast_max_pool, x, size, weights),
                         _pool_value_and_vjp(xla_max_pool, x, size, weights), strict=True):
        np.testing.assert_array_equal(got, want)


def test_fast_max_pool_sends_a_tied_gradient_to_the_first_maximum_as_xla_does():
    """Ties are common after a ReLU: the first maximum of a window, in D, H, W order, gets it."""
    rng = np.random.default_rng(4)
    weights = jnp.asarray(rng.normal(size=(3, 2, 2, 3, 16)), dtype=jnp.float32)
    constant = jnp.zeros((3, 4, 4, 6, 16), dtype=jnp.float32)
    first_of_each_window = np.zeros(constant.shape, dtype=np.float32)
    first_of_each_window[:, ::2, ::2, ::2] = weights
    _, grad = _pool_value_and_vjp(fast_max_pool, constant, 2, weights)
    np.testing.assert_array_equal(grad, first_of_each_window)
    binary = jnp.asarray(rng.integers(0, 2, size=constant.shape), dtype=jnp.float32)
    for got, want in zip(_pool_value_and_vjp(fast_max_pool, binary, 2, weights),
                         _pool_value_and_vjp(xla_max_pool, binary, 2, weights), strict=True):
        np.testing.assert_array_equal(got, want)


def _conv_relu_pool_and_gradients(conv_relu_pool, size):
    def run(x, w, b, cotangent):
        out, layer_vjp = jax.vjp(lambda x, w, b: conv_relu_pool(x, w, b, size), x, w, b)
        return out, *layer_vjp(cotangent)
    return jax.jit(run)


@pytest.mark.parametrize(("shape", "kernel", "size"), [
    ((2, 12, 12, 12, 1), (5, 5, 5, 1, 10), 3),
    ((3, 8, 6, 10, 1), (3, 5, 3, 1, 4), 2),
    ((2, 7, 8, 9, 1), (3, 3, 5, 1, 20), 3),    # more features than one vector holds
    ((2, 10, 10, 10, 1), (5, 5, 5, 1, 6), 3),   # the last windows clipped
    ((2, 10, 9, 11, 1), (3, 3, 3, 1, 5), 4),    # SAME pooling's windows start before the grid
    ((2, 8, 8, 8, 3), (3, 3, 3, 3, 5), 2),      # more than one channel: the composed layers
])
def test_fast_conv_relu_pool_equals_the_native_layers_with_their_gradients(shape, kernel, size):
    rng = np.random.default_rng(3)
    x = jnp.asarray(rng.random(shape) < 0.1, dtype=jnp.float32) * rng.normal(size=shape)
    w = jnp.asarray(rng.normal(size=kernel), dtype=jnp.float32)
    b = jnp.asarray(rng.normal(size=kernel[-1]), dtype=jnp.float32)
    native = _conv_relu_pool_and_gradients(implementation("native").conv_relu_pool, size)
    pooled = jax.eval_shape(lambda: implementation("native").conv_relu_pool(x, w, b, size))
    cotangent = jnp.asarray(rng.normal(size=pooled.shape), dtype=jnp.float32)
    expected = native(x, w, b, cotangent)
    actual = _conv_relu_pool_and_gradients(implementation("fast").conv_relu_pool, size)(
        x, w, b, cotangent)
    for got, want in zip(actual, expected, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("side", [9, 10])  # windows that tile the grid, and clipped ones
def test_the_raw_grid_goes_through_conv_relu_pool_in_one_kernel_with_the_unfused_outputs(side):
    rng = np.random.default_rng(4)
    x = jnp.asarray(rng.random((4, side, side, side, 1)) < 0.05, dtype=jnp.float32)
    w = jnp.asarray(rng.normal(size=(5, 5, 5, 1, 10)), dtype=jnp.float32)
    b = jnp.asarray(rng.normal(size=10), dtype=jnp.float32)
    fused = implementation("fast").conv_relu_pool
    jaxpr = str(jax.make_jaxpr(jax.grad(lambda w, b: fused(x, w, b, 3).sum(), (0, 1)))(w, b))
    assert set(re.findall(r"voxgrasp_\w+", jaxpr)) == {
        "voxgrasp_sparse_conv_relu_pool", "voxgrasp_sparse_conv_relu_pool_gradient"}
    unfused = jax.numpy.maximum(fast_conv_general_dilated(
        x, w, (1, 1, 1), "SAME", dimension_numbers=NDHWC) + b, 0)
    np.testing.assert_array_equal(jax.jit(fused, static_argnums=3)(x, w, b, 3),
                                  xla_max_pool(unfused, 3))


def test_windows_that_relu_zeroes_pass_no_gradient():
    x = jnp.ones((1, 6, 6, 6, 1), jnp.float32)
    w = jnp.full((3, 3, 3, 1, 2), 0.1, jnp.float32)
    b = jnp.asarray([-10.0, 0.0], jnp.float32)   # feature 0: every value below 0
    dw, db = jax.grad(
        lambda w, b: implementation("fast").conv_relu_pool(x, w, b, 2).sum(), (0, 1))(w, b)
    assert db[0] == 0 and not np.any(dw[..., 0])
    assert db[1] == 27 and np.all(dw[..., 1] > 0)   # 27 windows, each sends its gradient once


def test_fused_gradients_are_bitwise_repeatable():
    rng = np.random.default_rng(5)
    x = jnp.asarray(rng.random((16, 12, 12, 12, 1)) < 0.2, dtype=jnp.float32)
    w = jnp.asarray(rng.normal(size=(5, 5, 5, 1, 10)), dtype=jnp.float32)
    b = jnp.asarray(rng.normal(size=10), dtype=jnp.float32)
    grad = jax.jit(jax.grad(lambda w, b: (fast_conv_relu_pool(x, w, b, 3)**2).sum(), (0, 1)))
    first = [np.asarray(g) for g in grad(w, b)]
    for _ in range(5):
        for got, want in zip(grad(w, b), first, strict=True):
            np.testing.assert_array_equal(np.asarray(got), want)
