"""benchmarks.world_frame: real scans moved into a robot's world frame, their labels kept."""

import numpy as np
import pytest

from benchmarks.world_frame import camera_to_world, write_moved
from shapes import InputError


def test_the_camera_stands_at_its_height_looking_along_x_and_down_by_its_pitch():
    pose = camera_to_world(1.2, 30.0, offset=(3.0, 2.0, 0.0))
    assert np.allclose(pose[:3, 3], [3.0, 2.0, 1.2])
    forward, down = pose[:3, 2], pose[:3, 1]
    assert np.allclose(forward, [np.cos(np.radians(30)), 0, -np.sin(np.radians(30))])
    assert down[2] < 0 and np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3))
    assert np.isclose(np.linalg.det(pose[:3, :3]), 1.0)  # a rotation, no mirror


def test_a_moved_cloud_keeps_its_labels_and_missing_depth(tmp_path):
    import open3d as o3d

    points = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [np.nan, np.nan, np.nan]])
    cloud = o3d.t.geometry.PointCloud()
    cloud.point["positions"] = o3d.core.Tensor(points.astype(np.float32))
    cloud.point["label"] = o3d.core.Tensor(np.array([[20], [30], [0]], np.uint32))
    o3d.t.io.write_point_cloud(str(tmp_path / "scan.pcd"), cloud)
    pose = camera_to_world(1.2, 45.0)
    assert write_moved(tmp_path / "scan.pcd", tmp_path / "out" / "scan.pcd", pose) == 3
    moved = o3d.t.io.read_point_cloud(str(tmp_path / "out" / "scan.pcd"))
    assert moved.point["label"].numpy().ravel().tolist() == [20, 30, 0]
    expected = points[:2] @ pose[:3, :3].T + pose[:3, 3]
    assert np.allclose(moved.point["positions"].numpy()[:2], expected, atol=1e-6)
    assert np.isnan(moved.point["positions"].numpy()[2]).all()
    (tmp_path / "broken.pcd").write_text("not a cloud")
    with pytest.raises(InputError, match="no points could be read"):
        write_moved(tmp_path / "broken.pcd", tmp_path / "out" / "broken.pcd", pose)
