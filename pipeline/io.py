"""Point clouds in and out: PCD, PLY and XYZ files with per-point fields; their length unit
scaled to metres; merging; downsampling.

A `Cloud` keeps positions (N x 3, float64) and any extra per-point fields of the file (a mOSD
scan's `label`, colours), row for row. Non-finite points (an organized Kinect frame's missing
depth) are dropped on reading.
"""

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline import checks
from shapes import InputError

SUFFIXES = (".pcd", ".ply", ".xyz")
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}  # a length unit in metres


@dataclass
class Cloud:
    """Positions and per-point fields; `viewpoint` is the sensor's position in the cloud's frame."""

    points: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    viewpoint: np.ndarray = field(default_factory=lambda: np.zeros(3))
    source: str = ""

    def __len__(self) -> int:
        return len(self.points)

    def select(self, index) -> "Cloud":
        """The points at `index` (a boolean mask or indices), with their fields."""
        return Cloud(self.points[index], {k: v[index] for k, v in self.fields.items()},
                     self.viewpoint, self.source)


def read_cloud(path) -> Cloud:
    """Read a .pcd, .ply or .xyz file; finite points only, every per-point field kept."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise InputError(f"{path}: unknown point cloud format (known: {', '.join(SUFFIXES)})")
    if not path.is_file():
        raise InputError(f"{path} does not exist")
    if path.suffix.lower() == ".xyz":
        points, fields = _read_xyz(path)
    else:
        import open3d as o3d

        tensor = o3d.t.io.read_point_cloud(str(path))
        if "positions" not in tensor.point or len(tensor.point.positions) == 0:
            raise InputError(f"{path}: no points could be read (empty or malformed file)")
        points = tensor.point.positions.numpy().astype(np.float64)
        fields = {name: _column(tensor.point[name].numpy()) for name in tensor.point
                  if name != "positions"}
    finite = np.isfinite(points).all(axis=1)
    if not finite.any():
        raise InputError(f"{path}: all {len(points)} points are NaN or infinite")
    cloud = Cloud(points, fields, _viewpoint(path), str(path))
    return cloud if finite.all() else cloud.select(finite)


def unit_length(units) -> float:
    """Metres per `units`, a key of UNITS."""
    checks.choice("units", units, UNITS)
    return UNITS[units]


def in_metres(cloud: Cloud, units: str) -> Cloud:
    """`cloud` (positions and viewpoint) read in `units`, scaled to metres."""
    scale = unit_length(units)
    return Cloud(cloud.points * scale, cloud.fields, cloud.viewpoint * scale, cloud.source)


def merge(clouds: list[Cloud]) -> Cloud:
    """Views of one scene in one frame as one cloud; fields that every view has are kept."""
    if not clouds:
        raise InputError("nothing to merge: no clouds given")
    shared = sorted(set.intersection(*(set(c.fields) for c in clouds)))
    return Cloud(np.concatenate([c.points for c in clouds]),
                 {name: np.concatenate([c.fields[name] for c in clouds]) for name in shared},
                 np.mean([c.viewpoint for c in clouds], axis=0),
                 " + ".join(c.source for c in clouds))


def voxel_centroids(points: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """The centroids of the occupied voxels of edge `voxel`, and each point's voxel (an index
    into them)."""
    if not voxel > 0:
        raise InputError(f"voxel size must be > 0, got {voxel}")
    cells = np.floor((points - points.min(axis=0)) / voxel).astype(np.int64)
    extent = cells.max(axis=0) + 1
    keys = (cells[:, 0] * extent[1] + cells[:, 1]) * extent[2] + cells[:, 2]
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    centroids = np.zeros((len(counts), 3))
    np.add.at(centroids, inverse, points)
    return centroids / counts[:, None], inverse


def voxel_downsample(cloud: Cloud, voxel: float) -> Cloud:
    """One point per occupied voxel of edge `voxel`: the centroid, with the fields of the point
    nearest to it (so labels stay labels instead of being averaged)."""
    centroids, inverse = voxel_centroids(cloud.points, voxel)
    distance = np.linalg.norm(cloud.points - centroids[inverse], axis=1)
    # For each voxel, its point nearest the centroid: sort by (voxel, distance), take the first.
    order = np.lexsort((distance, inverse))
    first = order[np.r_[0, np.flatnonzero(np.diff(inverse[order])) + 1]]
    return Cloud(centroids, {k: v[first] for k, v in cloud.fields.items()}, cloud.viewpoint,
                 cloud.source)


def write_ply(path, points: np.ndarray, colors: np.ndarray | None = None) -> None:
    """Write points (and 0..1 RGB colours) as a binary PLY file, atomically."""
    import open3d as o3d

    from shapes.atomic import atomic_path

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, float)))
    if colors is not None:
        cloud.colors = o3d.utility.Vector3dVector(np.asarray(colors, float))
    with atomic_path(path) as tmp:
        if not o3d.io.write_point_cloud(str(tmp), cloud):
            raise OSError(f"could not write {path}")


def _read_xyz(path: Path) -> tuple[np.ndarray, dict]:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data": handled
            table = np.loadtxt(path, ndmin=2, comments="#")
    except ValueError as error:
        raise InputError(f"{path}: not an XYZ file ({error})") from None
    if table.size == 0:
        raise InputError(f"{path}: no points could be read (empty file)")
    if table.shape[1] < 3:
        raise InputError(f"{path}: an XYZ file needs at least 3 columns, got {table.shape[1]}")
    extra = {f"column{i}": table[:, i] for i in range(3, table.shape[1])}
    return table[:, :3], extra


def _column(values: np.ndarray) -> np.ndarray:
    return values[:, 0] if values.ndim == 2 and values.shape[1] == 1 else values


def _viewpoint(path: Path) -> np.ndarray:
    """A PCD file's VIEWPOINT translation; the origin otherwise (a depth camera's frame)."""
    if path.suffix.lower() == ".pcd":
        with open(path, "rb") as handle:
            for _ in range(12):
                line = handle.readline().decode("ascii", "replace").split()
                if line and line[0] == "VIEWPOINT" and len(line) >= 4:
                    return np.array([float(v) for v in line[1:4]])
    return np.zeros(3)
