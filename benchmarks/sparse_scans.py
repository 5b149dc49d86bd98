"""The real scans as a sparser sensor gives them, for `evaluate.py` to score the pipeline on:
every cloud voxel-downsampled to a coarser point spacing (a Kinect farther away, a
low-resolution time-of-flight camera, or a cloud a robot stored on a 1 cm grid), or with only
one image row in N kept (a sensor that scans lines: a multi-line lidar, a depth image decimated
by rows; dense along each line, 1-3 cm between lines).

    python -m benchmarks.sparse_scans [--manifest ../shared/real/manifest.csv]
        [--out outputs/sparse_scans] [--spacing 0.01] [--rows N]
    python evaluate.py real=outputs/sparse_scans/manifest.csv

`--spacing` keeps one point per occupied cube of that side (metres), the centroid, with the
other fields (the labels) of the point nearest to it; `--rows N` keeps the points of every N-th
row of a Kinect's image (focal length KINECT_FOCAL_PX), read off each point's direction from the
sensor in its camera frame (x right, y down, z forward, as the scans are), before any grid; with
neither, `--spacing 0.01`. Each cloud keeps its sensor position. The clouds and a manifest of
their rows go to `--out`; the last line printed is the command that scores them.
"""

from pathlib import Path

import numpy as np

from benchmarks.rewritten_scans import rewrite_main
from pipeline import checks
from pipeline.io import Cloud, read_cloud, voxel_downsample
from shapes.pcd import write_pcd

KINECT_FOCAL_PX = 525.0  # a Kinect v1's 640 x 480 depth image: one row per 1/525 of the depth


def image_rows(cloud: Cloud, every: int) -> Cloud:
    """The points of `cloud` on every `every`-th row of a pinhole image about its optical axis
    (row 0 through the axis), seen from its viewpoint in its camera frame."""
    relative = cloud.points - cloud.viewpoint
    with np.errstate(divide="ignore", invalid="ignore"):
        row = np.round(KINECT_FOCAL_PX * relative[:, 1] / relative[:, 2])
    return cloud.select(np.isfinite(row) & (relative[:, 2] > 0) & (row % every == 0))


def write_sparse(source: Path, target: Path, spacing: float | None = None,
                 rows: int | None = None) -> str:
    """The cloud at `source` with one image row in `rows` kept, then downsampled to `spacing`
    (either may be None: not done), into `target` (a PCD, every numeric field and the viewpoint
    kept); returns how many points it kept of how many."""
    cloud = read_cloud(source)
    sparse = cloud if rows is None else image_rows(cloud, rows)
    sparse = sparse if spacing is None else voxel_downsample(sparse, spacing)
    fields = {name: values for name, values in sparse.fields.items()
              if values.ndim == 1 and values.dtype.kind in "fiu"}
    target.parent.mkdir(parents=True, exist_ok=True)
    write_pcd(target, sparse.points, fields, sparse.viewpoint)
    return f"{len(sparse)} of {len(cloud)} points"


def main() -> None:
    def writer(args):
        # Neither option: the 1 cm grid, as before there were rows.
        spacing = 0.01 if args.spacing is None and args.rows is None else args.spacing
        if spacing is not None:
            checks.positive("spacing", spacing)
        if args.rows is not None:
            checks.count("rows", args.rows)
        return lambda source, target: write_sparse(source, target, spacing, args.rows)

    rewrite_main(__doc__, "sparse_scans", {"--spacing": {"type": float, "default": None},
                                           "--rows": {"type": int, "default": None}},
                 writer, suffix=".pcd")


if __name__ == "__main__":
    main()
