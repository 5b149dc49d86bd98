"""benchmarks.throughput's roofline pieces: XLA's FLOP count of a forward pass and the peaks it
is measured against."""

import numpy as np
import pytest

from benchmarks.throughput import float32_flops_per_cycle, forward_flops, matmul_peak
from tests.helpers import compose_config, run_module


def test_the_forward_count_grows_with_the_grid_as_the_convolutions_do():
    small, large = (forward_flops(compose_config("throughput", f"grid={g}"),
                                  np.zeros((1, g, g, g), np.float32))
                    for g in (20, 30))
    # The first layer dominates: its output grows with the grid's volume, (30/20)^3 = 3.4.
    assert 2.5 < large / small < 3.6
    assert 1e8 < large < 2e8  # the thesis net: ~119 MFLOP per 30^3 sample


def test_the_matmul_peak_is_a_rate_of_a_dense_product():
    assert 1e8 < matmul_peak(size=256, repeats=2) < 1e15


def _cpuinfo(vendor, family, flags):
    return (f"processor\t: 0\nvendor_id\t: {vendor}\ncpu family\t: {family}\n"
            f"cpu MHz\t\t: 2600.000\nflags\t\t: fpu sse2 avx2 fma {flags}\n")


def test_the_nominal_peak_counts_zen_4s_avx_512_as_256_bit_halves():
    assert float32_flops_per_cycle(_cpuinfo("GenuineIntel", 6, "avx512f avx512bw")) == 64
    assert float32_flops_per_cycle(_cpuinfo("AuthenticAMD", 25, "avx512f avx512_bf16")) == 32
    assert float32_flops_per_cycle(_cpuinfo("AuthenticAMD", 25, "")) is None   # Zen 3: AVX2


@pytest.mark.parametrize(("override", "message"), [
    ("batch=0", "error: batch must be >= 1, got 0"),
    ("steps=abc", "error: steps must be an integer, got 'abc'"),
    ("conv=bogus", "error: model thesis: unknown convolution 'bogus'"),
])
def test_a_bad_setting_is_one_line(tmp_path, override, message):
    done = run_module("benchmarks.throughput", override, cwd=tmp_path)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message)
