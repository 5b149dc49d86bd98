"""The real scans as a sparser sensor gives them: every cloud voxel-downsampled to a coarser point
spacing (a Kinect farther away, a low-resolution time-of-flight camera or a lidar, or a cloud a
robot stored on a 1 cm grid), for `evaluate.py` to score the pipeline on.

    python -m benchmarks.sparse_scans [--manifest ../shared/real/manifest.csv]
        [--out outputs/sparse_scans] [--spacing 0.01]
    python evaluate.py real=outputs/sparse_scans/manifest.csv

Each cloud keeps one point per occupied cube of side `--spacing` (metres), the centroid, with the
other fields (the labels) of the point nearest to it, and its sensor position. The clouds and a
manifest of their rows go to `--out`; the last line printed is the command that scores them.
"""

from pathlib import Path

from benchmarks.rewritten_scans import rewrite_main
from pipeline import checks
from pipeline.io import read_cloud, voxel_downsample
from shapes.pcd import write_pcd


def write_sparse(source: Path, target: Path, spacing: float) -> str:
    """The cloud at `source` downsampled to `spacing` into `target` (a PCD, every numeric field
    and the viewpoint kept); returns how many points it kept of how many."""
    cloud = read_cloud(source)
    sparse = voxel_downsample(cloud, spacing)
    fields = {name: values for name, values in sparse.fields.items()
              if values.ndim == 1 and values.dtype.kind in "fiu"}
    target.parent.mkdir(parents=True, exist_ok=True)
    write_pcd(target, sparse.points, fields, sparse.viewpoint)
    return f"{len(sparse)} of {len(cloud)} points"


def main() -> None:
    def writer(args):
        checks.positive("spacing", args.spacing)
        return lambda source, target: write_sparse(source, target, args.spacing)

    rewrite_main(__doc__, "sparse_scans", {"--spacing": {"type": float, "default": 0.01}}, writer,
                 suffix=".pcd")


if __name__ == "__main__":
    main()
