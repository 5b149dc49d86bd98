"""Shared fixtures: small dataset specs."""

import pytest

from shapes.dataset import DatasetSpec, RimSpec
from shapes.scanner import ScannerSpec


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

