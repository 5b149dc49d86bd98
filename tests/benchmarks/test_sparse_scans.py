"""benchmarks.sparse_scans: real scans on a coarser grid, their labels and sensor position kept."""

import numpy as np
import pytest

from benchmarks.sparse_scans import KINECT_FOCAL_PX, write_sparse
from pipeline.io import read_cloud
from shapes import InputError
from shapes.pcd import write_pcd


def test_a_sparse_cloud_keeps_one_labelled_point_per_cell_and_its_viewpoint(tmp_path):
    u = np.arange(0, 0.1, 0.002)  # 2 mm apart: 25 points per 1 cm cell
    x, y = np.meshgrid(u, u)
    points = np.c_[x.ravel(), y.ravel(), np.full(x.size, 1.0)]
    labels = np.where(points[:, 0] < 0.05, 20, 30).astype(np.uint32)
    write_pcd(tmp_path / "scan.pcd", points, {"label": labels}, viewpoint=(0.1, 0.2, 0.3))
    assert write_sparse(tmp_path / "scan.pcd", tmp_path / "out" / "scan.pcd", 0.01) == (
        "100 of 2500 points")
    sparse = read_cloud(tmp_path / "out" / "scan.pcd")
    assert len(sparse) == 100 and np.allclose(sparse.viewpoint, [0.1, 0.2, 0.3])
    nearest = np.sort(np.linalg.norm(sparse.points[:, None] - sparse.points[None], axis=2))[:, 1]
    assert np.allclose(nearest, 0.01, atol=1.5e-3)  # the cells' centroids, 1 cm apart
    # Each point keeps the label of its cell's points, never an average of two.
    assert set(np.unique(sparse.fields["label"])) == {20, 30}
    assert np.all((sparse.fields["label"] == 20) == (sparse.points[:, 0] < 0.05))


def test_a_broken_cloud_is_refused_by_name(tmp_path):
    (tmp_path / "broken.pcd").write_text("not a cloud")
    with pytest.raises(InputError, match=r"broken\.pcd: no points could be read"):
        write_sparse(tmp_path / "broken.pcd", tmp_path / "out" / "broken.pcd", 0.01)


def test_a_scan_in_lines_keeps_every_nth_image_row_and_can_then_be_gridded(tmp_path):
    # A wall 1 m ahead, one line of points 1 mm apart through each of an image's rows -52..52.
    x, y = np.meshgrid(np.arange(-0.1, 0.1, 0.001), np.arange(-52, 53) / KINECT_FOCAL_PX)
    points = np.c_[x.ravel(), y.ravel(), np.full(x.size, 1.0)]
    write_pcd(tmp_path / "wall.pcd", points, {"label": np.ones(len(points), np.uint32)})
    write_sparse(tmp_path / "wall.pcd", tmp_path / "lines.pcd", rows=8)
    lines = read_cloud(tmp_path / "lines.pcd")
    rows = np.round(KINECT_FOCAL_PX * lines.points[:, 1] / lines.points[:, 2])
    assert np.array_equal(np.unique(rows), np.arange(-48, 49, 8))  # one in 8, 1.5 cm apart
    assert len(lines) == 13 * 200  # whole rows
    assert write_sparse(tmp_path / "wall.pcd", tmp_path / "both.pcd", 0.01, rows=8) == (
        f"{13 * 20} of {len(points)} points")  # then one point per 1 cm along each row
