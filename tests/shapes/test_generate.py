import numpy as np
import pytest
import yaml

from shapes import CLASSES
from shapes.dataset import DatasetSpec, load_split
from shapes.generate import summary_table
from tests.helpers import compose_config, run_module


def test_the_default_config_is_the_thesis_dataset():
    spec = DatasetSpec.from_config(compose_config("generate"))
    assert spec.splits == {"train": 3000, "val": 800, "test": 300}
    assert spec.proportions == {"cube": 8, "cylinder": 8, "cone": 4, "sphere": 6}
    # The YAML files and the dataclass defaults say the same, so the Python API matches the CLI.
    assert spec == DatasetSpec()


def test_overrides_choose_seed_sizes_and_proportions():
    spec = DatasetSpec.from_config(compose_config("generate", "seed=1", "splits.train=6000",
                                                  "proportions=uniform"))
    assert (spec.seed, spec.splits["train"]) == (1, 6000)
    assert spec.proportions == dict.fromkeys(CLASSES, 1)
    custom = DatasetSpec.from_config(compose_config("generate", "proportions.cone=10",
                                                    "proportions.sphere=0"))
    assert custom.proportions == {"cube": 8, "cylinder": 8, "cone": 10, "sphere": 0}


def test_the_open_set_proportions_add_other_and_families_are_chosen():
    spec = DatasetSpec.from_config(compose_config("generate", "proportions=open_set",
                                                  "negatives=[torus,bowl]"))
    assert spec.proportions == {"cube": 8, "cylinder": 8, "cone": 4, "sphere": 6, "other": 6}
    assert spec.negatives == ("torus", "bowl") and spec.classes == (*CLASSES, "other")


@pytest.mark.slow
def test_generate_writes_a_dataset_and_a_summary(tmp_path):
    out = tmp_path / "data"
    result = run_module("shapes.generate", f"out={out}", "splits.train=24", "splits.val=8",
                        "splits.test=4", "proportions=uniform", "seed=1", "workers=1",
                        cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert f"wrote 36 shapes to {out}" in result.stdout
    assert "train     6         6     6       6     24" in result.stdout
    voxels, _, _ = load_split(out, "train")
    assert voxels.shape == (24, 30, 30, 30)
    record = yaml.safe_load((out / "dataset.yaml").read_text())
    assert record["seed"] == 1 and record["proportions"] == dict.fromkeys(CLASSES, 1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data"]  # Hydra wrote nothing else


@pytest.mark.parametrize(("override", "message"), [
    ("+proportions.pyramid=2", "unknown class 'pyramid' in proportions"),
    ("proportions.cone=-1", "proportions must be finite and >= 0"),
    ("proportions={cube:0,cylinder:0,cone:0,sphere:0}", "proportions are all zero"),
    ("splits.val=0", "splits.val must be a positive integer"),
    ("voxel.size=4", "voxel.size must be an integer >= 8"),
    ("format=ply", "format must be one of voxels, points, both"),
    ("negatives=[torus,donut]", "unknown negative family 'donut'"),
])
@pytest.mark.slow
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, override, message):
    out = tmp_path / "data"
    result = run_module("shapes.generate", f"out={out}", override, cwd=tmp_path)
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert not out.exists()


@pytest.mark.slow
def test_unwritable_out_is_named(tmp_path):
    (tmp_path / "file").write_text("")
    result = run_module("shapes.generate", f"out={tmp_path}/file/data", cwd=tmp_path)
    assert result.returncode != 0
    assert result.stderr.startswith("error: cannot write to out=")


def test_summary_table_counts_per_class_and_split():
    table = summary_table({"train": np.array([0, 0, 1, 3]), "val": np.array([2])})
    assert table.splitlines() == [
        "split  cube  cylinder  cone  sphere  total",
        "train     2         1     0       1      4",
        "val       0         0     1       0      1",
    ]
    with_other = summary_table({"train": np.array([4, 0, 4])}, (*CLASSES, "other"))
    assert with_other.splitlines()[1] == "train     1         0     0       0      2      3"
