"""Writing PCD files: points, per-point fields and the sensor's position in the header's
VIEWPOINT, binary, in the form `pipeline.io.read_cloud` reads back (Open3D's reader, and the
VIEWPOINT line)."""

import numpy as np

from shapes.atomic import atomic_path
from shapes.errors import InputError

# NumPy's kind of a field's values -> PCD's TYPE letter.
PCD_TYPES = {"f": "F", "i": "I", "u": "U"}


def write_pcd(path, points: np.ndarray, fields: dict[str, np.ndarray] | None = None,
              viewpoint=(0.0, 0.0, 0.0)) -> None:
    """Write points (N x 3) and per-point numeric fields as a binary PCD file, atomically; the
    positions are stored as float32, every field as its own dtype."""
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"points must be N x 3, got shape {points.shape}")
    columns = {"x": points[:, 0].astype(np.float32), "y": points[:, 1].astype(np.float32),
               "z": points[:, 2].astype(np.float32)}
    for name, values in (fields or {}).items():
        values = np.asarray(values)
        if values.shape != (len(points),) or values.dtype.kind not in PCD_TYPES:
            raise InputError(f"PCD field {name!r} must be one number per point, got "
                             f"{values.dtype} values of shape {values.shape}")
        columns[name] = values
    records = np.empty(len(points), [(name, v.dtype.newbyteorder("<"))
                                     for name, v in columns.items()])
    for name, values in columns.items():
        records[name] = values
    header = "\n".join([
        "# .PCD v0.7 - Point Cloud Data file format", "VERSION 0.7",
        "FIELDS " + " ".join(columns),
        "SIZE " + " ".join(str(v.dtype.itemsize) for v in columns.values()),
        "TYPE " + " ".join(PCD_TYPES[v.dtype.kind] for v in columns.values()),
        "COUNT " + " ".join("1" for _ in columns),
        f"WIDTH {len(points)}", "HEIGHT 1",
        "VIEWPOINT " + " ".join(f"{float(v):.9g}" for v in viewpoint) + " 1 0 0 0",
        f"POINTS {len(points)}", "DATA binary", ""])
    with atomic_path(path) as tmp:
        tmp.write_bytes(header.encode("ascii") + records.tobytes())
