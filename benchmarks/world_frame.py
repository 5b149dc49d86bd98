"""The real scans as a robot stores them: in a world frame with z up (ROS's REP 103) and no
sensor position, for `evaluate.py` to score the pipeline on clouds that are not in their camera's
optical frame.

    python -m benchmarks.world_frame [--manifest ../shared/real/manifest.csv]
        [--out outputs/world_frame] [--height 1.2] [--pitch 45] [--offset 0 0 0]
    python evaluate.py real=outputs/world_frame/manifest.csv

Each cloud of the manifest (in its depth camera's optical frame: x right, y down, z forward) is
moved into the frame of a robot whose camera stands `--height` above the origin, on the floor
beneath it, and looks along x and down by `--pitch`; `--offset` moves it on (a map frame). Its
other per-point fields (the labels) are kept, and its file records no sensor position. The clouds
and a manifest of their rows go to `--out`; the last line printed is the command that scores them.
"""

from pathlib import Path

import numpy as np

from benchmarks.rewritten_scans import rewrite_main
from pipeline import checks
from shapes import InputError
from shapes.atomic import atomic_path


def camera_to_world(height: float, pitch_deg: float, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The 4 x 4 pose of a camera `height` above the origin (plus `offset`) looking along x and
    down by `pitch_deg`: its optical axes (x right, y down, z forward) in the world (z up)."""
    pitch = np.radians(pitch_deg)
    forward = np.array([np.cos(pitch), 0.0, -np.sin(pitch)])
    right = np.array([0.0, -1.0, 0.0])
    pose = np.eye(4)
    pose[:3, :3] = np.stack([right, np.cross(forward, right), forward], axis=1)
    pose[:3, 3] = np.array([0.0, 0.0, height]) + np.asarray(offset, float)
    return pose


def write_moved(source: Path, target: Path, pose: np.ndarray) -> int:
    """The cloud at `source` moved by `pose` into `target` (a PCD, every field kept; NaN stays
    NaN); returns its number of points."""
    import open3d as o3d

    cloud = o3d.t.io.read_point_cloud(str(source))
    if "positions" not in cloud.point or not len(cloud.point["positions"]):
        raise InputError(f"{source}: no points could be read")
    points = cloud.point["positions"].numpy().astype(float)
    moved = points @ pose[:3, :3].T + pose[:3, 3]
    cloud.point["positions"] = o3d.core.Tensor(moved.astype(np.float32))
    target.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(target) as tmp:
        if not o3d.t.io.write_point_cloud(str(tmp), cloud):
            raise OSError(f"could not write {target}")
    return len(points)


def main() -> None:
    def writer(args):
        checks.positive("height", args.height)
        checks.angle("pitch", args.pitch)
        for value in args.offset:
            checks.number("offset", value)
        pose = camera_to_world(args.height, args.pitch, args.offset)
        return lambda source, target: f"{write_moved(source, target, pose)} points"

    rewrite_main(__doc__, "world_frame", {
        "--height": {"type": float, "default": 1.2}, "--pitch": {"type": float, "default": 45.0},
        "--offset": {"type": float, "nargs": 3, "default": (0.0, 0.0, 0.0)}}, writer,
        suffix=".pcd")


if __name__ == "__main__":
    main()
