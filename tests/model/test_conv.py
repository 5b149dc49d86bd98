import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax import lax

from model.conv import NDHWC, conv_implementation, folded_conv_general_dilated
from shapes import InputError


def _both(x, w, strides, padding):
    def native(x, w):
        return lax.conv_general_dilated(x, w, strides, padding, dimension_numbers=NDHWC)

    def folded(x, w):
        return folded_conv_general_dilated(x, w, strides, padding, dimension_numbers=NDHWC)

    return native, folded


@pytest.mark.parametrize(("shape", "kernel", "strides", "padding"), [
    ((2, 12, 12, 12, 1), (5, 5, 5, 1, 4), (1, 1, 1), "SAME"),
    ((2, 10, 9, 8, 3), (3, 3, 3, 3, 5), (1, 1, 1), "SAME"),
    ((2, 13, 13, 13, 2), (5, 5, 5, 2, 3), (2, 2, 2), "VALID"),
    ((1, 9, 10, 11, 2), (3, 5, 3, 2, 2), (2, 1, 1), ((1, 2), (2, 2), (0, 1))),
])
def test_folded_equals_native_forward_and_gradients(shape, kernel, strides, padding):
    rng = np.random.default_rng(0)
    x = jnp.asarray(rng.random(shape) < 0.3, dtype=jnp.float32)
    w = jnp.asarray(rng.normal(size=kernel), dtype=jnp.float32)
    native, folded = _both(x, w, strides, padding)
    expected, actual = native(x, w), folded(x, w)
    assert actual.shape == expected.shape
    np.testing.assert_allclose(actual, expected, rtol=1e-5, atol=1e-5)
    cotangent = jnp.asarray(rng.normal(size=expected.shape), dtype=jnp.float32)
    for got, want in zip(jax.vjp(folded, x, w)[1](cotangent), jax.vjp(native, x, w)[1](cotangent),
                         strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)


def test_unsupported_convolutions_go_to_xla():
    x = jnp.ones((1, 6, 6, 6, 4))
    w = jnp.ones((3, 3, 3, 2, 4))
    grouped = folded_conv_general_dilated(x, w, (1, 1, 1), "SAME", dimension_numbers=NDHWC,
                                          feature_group_count=2)
    expected = lax.conv_general_dilated(x, w, (1, 1, 1), "SAME", dimension_numbers=NDHWC,
                                        feature_group_count=2)
    np.testing.assert_array_equal(grouped, expected)


def test_auto_picks_folded_on_the_cpu_and_unknown_names_are_named():
    assert jax.default_backend() == "cpu"
    assert conv_implementation("auto") is folded_conv_general_dilated
    with pytest.raises(InputError, match="unknown convolution 'winograd'"):
        conv_implementation("winograd")
