"""The configs against the code: one source for each default, and every preset composes.

Each value that the configs set is also a dataclass default (so the code runs without Hydra); these
tests keep the two the same, so neither can drift.
"""

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from pipeline.scene import PipelineSpec
from shapes.dataset import DatasetSpec
from shapes.voxelize import VoxelSpec
from tests.helpers import REPO

CONFIGS = REPO / "configs"


def _compose(name, *overrides):
    with initialize_config_dir(str(CONFIGS), version_base="1.3"):
        return compose(name, overrides=list(overrides))


def test_the_pipeline_configs_equal_the_pipeline_defaults():
    for primary in ("pipeline", "evaluate"):
        assert PipelineSpec.from_config(_compose(primary)) == PipelineSpec()


def test_the_dataset_configs_equal_the_dataset_defaults():
    for primary in ("generate", "train"):
        assert DatasetSpec.from_config(_compose(primary)) == DatasetSpec()


def test_the_benchmark_grid_is_the_voxelizer_default():
    assert _compose("throughput").grid == VoxelSpec().size


def test_the_laser_preset_scales_every_length_of_the_kinect_preset():
    kinect, laser = PipelineSpec(), PipelineSpec.from_config(_compose("pipeline", "lengths=laser"))
    assert laser.voxel_size / kinect.voxel_size == pytest.approx(2.5)
    for name in ("normal_radius", "don_radius", "tolerance", "margin", "min_height",
                 "occluded_gap", "convex_gap"):
        assert getattr(laser.scene, name) / getattr(kinect.scene, name) == pytest.approx(2.5)
    assert laser.parts.normal_radius == laser.scene.normal_radius


@pytest.mark.parametrize(("primary", "group"), [
    ("train", "model"), ("train", "optim"), ("train", "proportions"), ("train", "experiment"),
    ("generate", "proportions"), ("pipeline", "lengths"), ("evaluate", "lengths"),
])
def test_every_preset_of_a_group_composes(primary, group):
    presets = sorted(p.stem for p in (CONFIGS / group).glob("*.yaml"))
    assert presets
    for preset in presets:
        config = _compose(primary, f"{group}={preset}")
        OmegaConf.resolve(config)  # every interpolation resolves
        if primary in ("generate", "train"):
            DatasetSpec.from_config(config)
        else:
            PipelineSpec.from_config(config)
