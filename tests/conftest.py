"""Shared fixtures (small dataset specs) and one XLA compilation cache for the whole run."""

import os
import shutil
import tempfile

import pytest

from shapes.dataset import DatasetSpec, RimSpec
from shapes.scanner import ScannerSpec

COMPILATION_CACHE = "JAX_COMPILATION_CACHE_DIR"
EVERY_COMPILE = {"JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"}  # not only those over 1 s


def pytest_configure(config):
    """Entry points run in subprocesses (and pytest-xdist's workers) compile the same programs
    again and again: they share a persistent compilation cache, made here for this run only
    (the workers inherit the variables) and removed at its end."""
    if hasattr(config, "workerinput") or COMPILATION_CACHE in os.environ:
        return
    config.compilation_cache = tempfile.mkdtemp(prefix="voxgrasp-xla-cache-")
    os.environ.update({COMPILATION_CACHE: config.compilation_cache, **EVERY_COMPILE})


def pytest_unconfigure(config):
    if hasattr(config, "compilation_cache"):
        shutil.rmtree(config.compilation_cache, ignore_errors=True)
        for name in (COMPILATION_CACHE, *EVERY_COMPILE):
            os.environ.pop(name, None)


@pytest.fixture
def small_spec() -> DatasetSpec:
    return DatasetSpec(seed=3, splits={"train": 40, "val": 12, "test": 8})


@pytest.fixture
def clean_spec() -> DatasetSpec:
    """Exact surfaces: no noise, no dropout, no floor rim."""
    return DatasetSpec(seed=5, splits={"train": 48}, proportions={"cube": 1, "cylinder": 1,
                                                                  "cone": 1, "sphere": 1},
                       rim=RimSpec(probability=0.0),
                       scanner=ScannerSpec(noise=False, dropout=0.0, grazing_deg=90.0))

