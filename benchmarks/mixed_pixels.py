"""The real scenes as a time-of-flight camera would give them: mixed ("flying") pixels at every
depth edge, for `evaluate.py` to score the pipeline on a sensor family it was not tuned on.

    python -m benchmarks.mixed_pixels [--manifest ../shared/real/manifest.csv]
        [--out outputs/mixed_pixels] [--rate 1.0] [--width 2] [--seed 0]
    python evaluate.py real=outputs/mixed_pixels/manifest.csv

A time-of-flight pixel that straddles a depth edge averages the two surfaces' returns, so the
camera reports a point on its line of sight somewhere between them. Each organized cloud of the
manifest (a depth image: mOSD's 640 x 480 Kinect scans) gets, at every pair of pixels along a
row or column that are at most MAX_GAP apart with only missing depth between them and whose
depths differ by more than EDGE_STEP, `--width` such pixels on the nearer side's edge, each with
probability `--rate`, at a depth drawn uniformly between the two. Their `label` is 0 (no object).
The clouds and a manifest of their rows go to `--out`; the last line printed is the command that
scores them.
"""

from pathlib import Path

import numpy as np

from benchmarks.rewritten_scans import rewrite_main
from pipeline import checks
from shapes import InputError
from shapes.atomic import atomic_path

EDGE_STEP = 0.03  # m between two pixels' depths: an edge
MAX_GAP = 12  # pixels: the widest run of missing depth (a structured-light shadow) bridged


def mixed_pixels(image: np.ndarray, rng: np.random.Generator, rate: float,
                 width: int) -> np.ndarray:
    """Mixed pixels (N x 3) for an organized cloud `image` (H x W x 3, NaN where no depth)."""
    rays = pixel_rays(image)
    found = []
    for depth, ray in ((image[..., 2], rays), (image[..., 2].T, rays.transpose(1, 0, 2))):
        for row in range(depth.shape[0]):
            finite = np.flatnonzero(np.isfinite(depth[row]))
            first, second = finite[:-1], finite[1:]
            near, far = depth[row, first], depth[row, second]
            edge = (second - first <= MAX_GAP) & (np.abs(near - far) > EDGE_STEP)
            for a, b in zip(first[edge], second[edge], strict=True):
                start, step = (a, 1) if depth[row, a] < depth[row, b] else (b, -1)
                low, high = sorted((depth[row, a], depth[row, b]))
                for pixel in range(start, start + step * width, step):
                    if rng.random() < rate:
                        found.append(ray[row, pixel] * rng.uniform(low, high))
    return np.array(found, float).reshape(-1, 3)


def pixel_rays(image: np.ndarray) -> np.ndarray:
    """Each pixel's line of sight at depth 1 (H x W x 3), missing depth included: the pinhole
    (x / z linear in the column, y / z in the row) fitted to the pixels that have depth."""
    rows, columns = np.nonzero(np.isfinite(image[..., 2]))
    seen = image[rows, columns]
    across = np.polyfit(columns, seen[:, 0] / seen[:, 2], 1)
    down = np.polyfit(rows, seen[:, 1] / seen[:, 2], 1)
    row, column = np.indices(image.shape[:2])
    return np.stack([np.polyval(across, column), np.polyval(down, row),
                     np.ones(image.shape[:2])], axis=-1)


def organized(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """A PCD depth image (H x W x 3, NaN where no depth) and its per-point labels (H x W)."""
    import open3d as o3d

    header = {}
    with open(path, "rb") as file:
        for line in file:
            words = line.decode("ascii", "replace").split()
            if words and words[0] in ("WIDTH", "HEIGHT"):
                header[words[0]] = int(words[1])
            if words and words[0] == "DATA":
                break
    width, height = header.get("WIDTH", 0), header.get("HEIGHT", 1)
    if height <= 1:
        raise InputError(f"{path}: not an organized cloud (height {height})")
    cloud = o3d.t.io.read_point_cloud(str(path))
    points = cloud.point["positions"].numpy().astype(float)
    if len(points) != width * height or "label" not in cloud.point:
        raise InputError(f"{path}: {len(points)} points with no label field for a "
                         f"{width} x {height} image")
    return points.reshape(height, width, 3), cloud.point["label"].numpy().reshape(height, width)


def write_scene(path: Path, image: np.ndarray, labels: np.ndarray, extra: np.ndarray) -> None:
    import open3d as o3d

    cloud = o3d.t.geometry.PointCloud()
    cloud.point["positions"] = o3d.core.Tensor(
        np.concatenate([image.reshape(-1, 3), extra]).astype(np.float32))
    cloud.point["label"] = o3d.core.Tensor(
        np.concatenate([labels.reshape(-1), np.zeros(len(extra), labels.dtype)])[:, None])
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        if not o3d.t.io.write_point_cloud(str(tmp), cloud):
            raise OSError(f"could not write {path}")


def main() -> None:
    def writer(args):
        checks.fraction("rate", args.rate)
        checks.count("width", args.width)
        checks.count("seed", args.seed, least=0)
        written = []

        def write(source: Path, target: Path) -> str:
            image, labels = organized(source)
            rng = np.random.default_rng([args.seed, len(written)])
            extra = mixed_pixels(image, rng, args.rate, args.width)
            write_scene(target, image, labels, extra)
            written.append(target)
            return f"{len(extra)} mixed pixels"

        return write

    rewrite_main(__doc__, "mixed_pixels", {
        "--rate": {"type": float, "default": 1.0}, "--width": {"type": int, "default": 2},
        "--seed": {"type": int, "default": 0}}, writer)


if __name__ == "__main__":
    main()
