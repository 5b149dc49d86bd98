import numpy as np
import pytest
import yaml

from shapes import CLASSES, InputError
from shapes import dataset as dataset_module
from shapes.dataset import (
    DatasetSpec,
    class_counts,
    generate,
    generate_sample,
    load_split,
    split_labels,
    write_dataset,
)


def test_splits_have_the_documented_arrays(small_spec, tmp_path):
    write_dataset(small_spec, tmp_path, workers=1)
    for split, size in small_spec.splits.items():
        with np.load(tmp_path / f"{split}.npz", allow_pickle=False) as data:
            assert data["voxels"].shape == (size, 30, 30, 30)
            assert data["voxels"].dtype == np.uint8
            assert set(np.unique(data["voxels"])) == {0, 1}
            assert data["labels"].shape == (size,)
            assert np.issubdtype(data["labels"].dtype, np.integer)
            assert tuple(data["classes"]) == CLASSES
    record = yaml.safe_load((tmp_path / "dataset.yaml").read_text())
    assert DatasetSpec.from_config(record) == small_spec
    assert record["counts"]["train"] == dict(zip(CLASSES, class_counts(40, small_spec.proportions)
                                                 .tolist(), strict=True))
    assert {"numpy", "open3d", "python"} <= set(record["versions"])


def test_partial_views_fill_a_few_percent_of_the_grid(small_spec):
    voxels = generate(small_spec, workers=1)["train"].voxels
    fill = voxels.mean(axis=(1, 2, 3))
    assert 0.005 < np.median(fill) < 0.08
    assert fill.min() > 0


@pytest.mark.parametrize(("total", "proportions", "expected"), [
    (3000, {"cube": 8, "cylinder": 8, "cone": 4, "sphere": 6}, [923, 923, 462, 692]),
    (800, {"cube": 8, "cylinder": 8, "cone": 4, "sphere": 6}, [246, 246, 123, 185]),
    (10, {"cube": 1, "cylinder": 1, "cone": 1, "sphere": 1}, [3, 3, 2, 2]),
    (7, {"sphere": 2, "cone": 1}, [0, 0, 2, 5]),
])
def test_class_counts_hold_the_proportions_exactly(total, proportions, expected):
    counts = class_counts(total, proportions)
    assert counts.tolist() == expected and counts.sum() == total


def test_each_split_holds_its_proportions(small_spec):
    for split, size in small_spec.splits.items():
        labels = split_labels(small_spec, split)
        assert np.bincount(labels, minlength=4).tolist() == \
            class_counts(size, small_spec.proportions).tolist()
        assert not (np.diff(labels) >= 0).all()  # shuffled, not sorted by class


def test_output_does_not_depend_on_the_worker_count(small_spec, tmp_path):
    write_dataset(small_spec, tmp_path / "one", workers=1)
    write_dataset(small_spec, tmp_path / "two", workers=2)
    for split in small_spec.splits:
        one = (tmp_path / "one" / f"{split}.npz").read_bytes()
        assert one == (tmp_path / "two" / f"{split}.npz").read_bytes()


def test_a_sample_can_be_regenerated_alone(small_spec):
    splits = generate(small_spec, workers=1, points=True)
    for index in (0, 17, 39):
        sample = generate_sample(small_spec, "train", index)
        assert np.array_equal(sample.voxels, splits["train"].voxels[index])
        assert np.array_equal(sample.points, splits["train"].points[index])
        assert sample.label == splits["train"].labels[index]


def test_seeds_and_splits_give_different_data(small_spec):
    base = generate_sample(small_spec, "train", 0)
    other_seed = generate_sample(DatasetSpec(seed=4, splits=small_spec.splits), "train", 0)
    other_split = generate_sample(small_spec, "val", 0)
    assert not np.array_equal(base.points[:10], other_seed.points[:10])
    assert not np.array_equal(base.points[:10], other_split.points[:10])


def test_points_lie_on_their_primitive(clean_spec):
    """With noise, dropout and rim off, every point is on the ideal surface of its class."""
    split = generate(clean_spec, workers=1, points=True)["train"]
    for points, primitive in zip(split.points, split.primitives, strict=True):
        tolerance = 0.01 * primitive.dims.max()  # the meshes are tessellated
        assert primitive.surface_distance(points.astype(float)).max() < tolerance


def test_classes_differ_in_geometry(clean_spec):
    """Boxes are made of planes and spheres have none; cylinders are round about their axis."""
    import open3d as o3d

    split = generate(clean_spec, workers=1, points=True)["train"]
    planar = {name: [] for name in CLASSES}
    for points, primitive in zip(split.points, split.primitives, strict=True):
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(float)))
        remaining, explained = cloud, 0
        for _ in range(3):
            if len(remaining.points) < 3:
                break
            _, inliers = remaining.segment_plane(0.004 * primitive.dims.max(), 3, 200,
                                                 probability=1.0)
            explained += len(inliers)
            remaining = remaining.select_by_index(inliers, invert=True)
        planar[primitive.kind].append(explained / len(points))
    assert min(planar["cube"]) > 0.97
    assert max(planar["sphere"]) < 0.6
    assert np.median(planar["cylinder"]) < np.median(planar["cube"])


def test_rim_leaves_floor_points_around_the_base(clean_spec):
    from scipy.spatial import cKDTree

    width = 0.01
    spec = DatasetSpec(seed=1, splits={"train": 12}, rim=dataset_module.RimSpec(
        probability=1.0, width=(width, width)))
    split = generate(spec, workers=1, points=True)["train"]
    for points, on_floor in zip(split.points, split.on_floor, strict=True):
        assert not on_floor.all()
        assert np.abs(points[on_floor, 2]).max(initial=0) < 0.04  # on the noisy floor...
        distance, _ = cKDTree(points[~on_floor]).query(points[on_floor])
        assert (distance <= width).all()  # ...and near the object, as clustering leaves it
    assert np.mean([on_floor.any() for on_floor in split.on_floor]) > 0.5
    none = generate(clean_spec, workers=1, points=True)["train"]
    assert not any(on_floor.any() for on_floor in none.on_floor)


def test_several_views_merge_into_one_cloud():
    one = DatasetSpec(seed=2, splits={"train": 8})
    many = DatasetSpec(seed=2, splits={"train": 8}, views=(5, 5))
    count = [sum(len(p) for p in generate(s, workers=1, points=True)["train"].points)
             for s in (one, many)]
    assert count[1] > 3 * count[0]


def test_points_file_round_trips(small_spec, tmp_path):
    splits = write_dataset(small_spec, tmp_path, fmt="both", workers=1)
    with np.load(tmp_path / "val_points.npz", allow_pickle=False) as data:
        offsets = data["offsets"]
        assert len(offsets) == small_spec.splits["val"] + 1
        for i in (0, 5):
            points = data["points"][offsets[i]:offsets[i + 1]]
            assert np.array_equal(points, splits["val"].points[i])
        assert data["rotation"].shape == (12, 3, 3)
        assert data["on_floor"].shape == data["points"].shape[:1]


def test_an_interrupted_write_leaves_no_complete_looking_dataset(small_spec, tmp_path,
                                                                 monkeypatch):
    write_dataset(small_spec, tmp_path, workers=1)
    real = dataset_module.iter_splits

    def interrupted(*args, **kwargs):
        for i, item in enumerate(real(*args, **kwargs)):
            if i == 1:
                raise KeyboardInterrupt
            yield item

    monkeypatch.setattr(dataset_module, "iter_splits", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_dataset(DatasetSpec(seed=9, splits=small_spec.splits), tmp_path, workers=1)
    assert not (tmp_path / "dataset.yaml").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["test.npz", "train.npz", "val.npz"]
    with pytest.raises(InputError, match="not a complete dataset"):
        load_split(tmp_path, "train")


def test_load_split_checks_what_it_reads(small_spec, tmp_path):
    write_dataset(small_spec, tmp_path, workers=1)
    voxels, labels, classes = load_split(tmp_path, "val")
    assert voxels.shape == (12, 30, 30, 30) and classes == CLASSES

    def broken(**arrays):
        np.savez(tmp_path / "val.npz", **({"voxels": voxels, "labels": labels,
                                            "classes": np.array(CLASSES)} | arrays))

    broken(voxels=voxels[:, :, :, :20])
    with pytest.raises(InputError, match="voxels must be N x s x s x s"):
        load_split(tmp_path, "val")
    broken(labels=labels[:5])
    with pytest.raises(InputError, match="5 labels for 12 grids"):
        load_split(tmp_path, "val")
    broken(labels=labels + 4)
    with pytest.raises(InputError, match=r"labels must lie in 0\.\.3"):
        load_split(tmp_path, "val")
    (tmp_path / "val.npz").write_text("not a zip file")
    with pytest.raises(InputError, match="is not a voxgrasp split"):
        load_split(tmp_path, "val")
    with pytest.raises(InputError, match="does not exist"):
        load_split(tmp_path, "missing")


@pytest.mark.parametrize(("config", "message"), [
    ({"proportions": {"pyramid": 1}}, "unknown class 'pyramid'"),
    ({"proportions": {"cube": -1, "sphere": 2}}, "must be finite and >= 0"),
    ({"proportions": {"cube": 0, "cylinder": 0, "cone": 0, "sphere": 0}}, "all zero"),
    ({"splits": {"train": 0}}, "splits.train must be a positive integer"),
    ({"splits": {"holdout": 5}}, "unknown split 'holdout'"),
    ({"voxel": {"size": 6}}, "^voxel.size must be an integer >= 8"),  # named once
    ({"scanner": {"dropout": 2}}, r"^scanner.dropout must be in \[0, 1\)"),
    ({"rim": {"probability": 2}}, r"^rim.probability must be in \[0, 1\]"),
    ({"voxel": {"resolution": 6}}, "unknown key voxel.resolution"),
    ({"seed": -1}, "seed must be a non-negative integer"),
    ({"views": [0, 2]}, "views must be a range"),
])
def test_bad_configs_are_named(config, message):
    with pytest.raises(InputError, match=message):
        DatasetSpec.from_config(config)


def test_unwritable_output_is_named_before_any_work(small_spec, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(InputError, match="cannot write to out="):
        write_dataset(small_spec, blocker / "data")
