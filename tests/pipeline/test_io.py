import numpy as np
import open3d as o3d
import pytest

from pipeline.io import Cloud, in_metres, merge, read_cloud, voxel_downsample, write_ply
from shapes import InputError


def _write_pcd(path, points, labels):
    cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(points.astype(np.float32)))
    cloud.point["label"] = o3d.core.Tensor(labels.astype(np.uint32)[:, None])
    assert o3d.t.io.write_point_cloud(str(path), cloud)


def test_pcd_keeps_labels_and_drops_non_finite_points(tmp_path):
    points = np.array([[0, 0, 1], [np.nan, np.nan, np.nan], [1, 2, 3], [np.inf, 0, 0]], float)
    _write_pcd(tmp_path / "scene.pcd", points, np.array([5, 0, 7, 9]))
    cloud = read_cloud(tmp_path / "scene.pcd")
    assert cloud.points.tolist() == [[0, 0, 1], [1, 2, 3]]
    assert cloud.fields["label"].tolist() == [5, 7]
    assert cloud.viewpoint.tolist() == [0, 0, 0]


def test_ply_and_xyz_are_read(tmp_path):
    points = np.random.default_rng(0).random((20, 3))
    write_ply(tmp_path / "a.ply", points, colors=np.full((20, 3), 0.5))
    ply = read_cloud(tmp_path / "a.ply")
    assert np.allclose(ply.points, points, atol=1e-6) and "colors" in ply.fields
    np.savetxt(tmp_path / "b.xyz", np.c_[points, np.arange(20)])
    xyz = read_cloud(tmp_path / "b.xyz")
    assert np.allclose(xyz.points, points) and xyz.fields["column3"].tolist() == list(range(20))


@pytest.mark.parametrize(("name", "content", "message"), [
    ("bad.pcd", "not a point cloud", "no points could be read"),
    ("empty.xyz", "", "no points could be read"),
    ("two.xyz", "1 2\n3 4\n", "needs at least 3 columns"),
    ("words.xyz", "a b c\n", "not an XYZ file"),
    ("nan.xyz", "nan nan nan\nnan 1 2\n", "all 2 points are NaN or infinite"),
    ("scan.las", "", "unknown point cloud format"),
])
def test_bad_files_are_named(tmp_path, name, content, message):
    (tmp_path / name).write_text(content)
    with pytest.raises(InputError, match=message):
        read_cloud(tmp_path / name)


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        read_cloud(tmp_path / "missing.pcd")


def test_a_cloud_in_millimetres_is_scaled_to_metres_with_its_viewpoint():
    cloud = Cloud(np.array([[1000.0, 20, 3]]), {"label": np.array([7])}, np.array([0, 0, 500.0]))
    metres = in_metres(cloud, "mm")
    assert np.allclose(metres.points, [[1.0, 0.02, 0.003]]) and metres.fields["label"] == [7]
    assert np.allclose(metres.viewpoint, [0, 0, 0.5])
    assert np.allclose(in_metres(cloud, "cm").points, [[10.0, 0.2, 0.03]])
    for units in ("inch", 0.001, None):
        with pytest.raises(InputError, match="units must be one of m, cm, mm, got"):
            in_metres(cloud, units)


def test_views_merge_with_their_common_fields():
    a = Cloud(np.zeros((2, 3)), {"label": np.array([1, 2]), "colors": np.zeros((2, 3))})
    b = Cloud(np.ones((3, 3)), {"label": np.array([3, 4, 5])})
    merged = merge([a, b])
    assert len(merged) == 5 and merged.fields["label"].tolist() == [1, 2, 3, 4, 5]
    assert set(merged.fields) == {"label"}
    with pytest.raises(InputError, match="no clouds"):
        merge([])


def test_downsampling_keeps_one_point_per_voxel_and_real_labels():
    # Two voxels of edge 1: three points in the first, one in the second.
    points = np.array([[0.1, 0.1, 0.1], [0.2, 0.2, 0.2], [0.9, 0.9, 0.9], [1.5, 0.5, 0.5]])
    cloud = Cloud(points, {"label": np.array([7, 8, 9, 4])})
    down = voxel_downsample(cloud, 1.0)
    assert len(down) == 2
    order = np.argsort(down.points[:, 0])
    assert np.allclose(down.points[order[0]], points[:3].mean(axis=0))
    # The labels are those of the points nearest each centroid, not their average.
    assert down.fields["label"][order].tolist() == [8, 4]
    with pytest.raises(InputError, match="voxel size must be > 0"):
        voxel_downsample(cloud, 0)
