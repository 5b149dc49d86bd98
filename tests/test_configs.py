"""The configs against the code: one source for each default, and every preset composes.

Each value that the configs set is also a dataclass default (so the code runs without Hydra); these
tests keep the two the same, so neither can drift.
"""

import pytest
from omegaconf import OmegaConf

from pipeline.scene import PipelineSpec
from shapes.dataset import DatasetSpec
from shapes.voxelize import VoxelSpec
from tests.helpers import REPO, compose_config

CONFIGS = REPO / "configs"


def test_the_pipeline_configs_equal_the_pipeline_defaults():
    for primary in ("pipeline", "evaluate"):
        assert PipelineSpec.from_config(compose_config(primary)) == PipelineSpec()


def test_the_dataset_configs_equal_the_dataset_defaults():
    for primary in ("generate", "train"):
        assert DatasetSpec.from_config(compose_config(primary)) == DatasetSpec()


def test_the_benchmark_grid_is_the_voxelizer_default():
    assert compose_config("throughput").grid == VoxelSpec().size


def test_the_laser_preset_scales_every_length_of_the_kinect_preset():
    kinect = PipelineSpec()
    laser = PipelineSpec.from_config(compose_config("pipeline", "lengths=laser"))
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
        config = compose_config(primary, f"{group}={preset}")
        OmegaConf.resolve(config)  # every interpolation resolves
        if primary in ("generate", "train"):
            DatasetSpec.from_config(config)
        else:
            PipelineSpec.from_config(config)
