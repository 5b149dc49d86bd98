"""The wall-time benchmarks' arguments: a bad one is one line, before anything runs."""

import pytest

from tests.helpers import run_module


@pytest.mark.parametrize(("module", "arguments", "message"), [
    ("benchmarks.pipeline_speed", ["--scenes", "0"], "error: --scenes must be >= 1, got 0"),
    ("benchmarks.pipeline_speed", ["--real", "nowhere"], "error: no scenes in nowhere/mosd/learn"),
    ("benchmarks.generate_speed", ["--repeat", "0"], "error: --repeat must be >= 1, got 0"),
    ("benchmarks.generate_speed", ["--repeat", "1", "splits.train=-3"],
     "error: splits.train must be a positive integer, got -3"),
])
def test_a_bad_argument_is_one_line(tmp_path, module, arguments, message):
    done = run_module(module, *arguments, cwd=tmp_path)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [message]
