"""Seconds per scene for the whole pipeline chain (read, downsample, segment, classify, fit,
grasp), on the real Kinect scenes beside the project (../shared/real/mosd/learn).

    python -m benchmarks.pipeline_speed [--scenes 10] [--real ../shared/real] [--plain]
        [--checkpoint default]

`--plain`: the classifier read once per grid, not averaged over its eight symmetries.

The last line is `scenes=N points_median=P seconds_median=S seconds_max=M`.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

from model.inference import Classifier
from pipeline import checks
from pipeline.io import read_cloud
from pipeline.scene import process_scene
from shapes import InputError

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "real"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--real", type=Path, default=REAL)
    parser.add_argument("--plain", action="store_true")
    parser.add_argument("--checkpoint", default="default", help="a checkpoint or an ensemble")
    args = parser.parse_args()
    try:
        measure(args.scenes, args.real, args.checkpoint, symmetric=not args.plain)
    except InputError as error:
        sys.exit(f"error: {error}")


def measure(scenes: int, real: Path, checkpoint: str, symmetric: bool) -> None:
    """The whole pipeline's wall time on each of the first `scenes` real scenes, and their
    summary line."""
    checks.count("--scenes", scenes)
    files = sorted((real / "mosd" / "learn").glob("*.pcd"))[:scenes]
    if not files:
        raise InputError(f"no scenes in {real}/mosd/learn")
    classifier = Classifier(checkpoint, symmetric=symmetric)
    process_scene(read_cloud(files[0]), classifier)  # compiles the classifier
    seconds, points = [], []
    for path in files:
        started = time.perf_counter()
        cloud = read_cloud(path)
        result, _ = process_scene(cloud, classifier)
        seconds.append(time.perf_counter() - started)
        points.append(len(cloud))
        print(f"{path.name}: {len(cloud)} finite points, {len(result['objects'])} objects, "
              f"{seconds[-1]:.2f} s")
    print(f"scenes={len(files)} points_median={statistics.median(points):.0f} "
          f"seconds_median={statistics.median(seconds):.2f} seconds_max={max(seconds):.2f}")


if __name__ == "__main__":
    main()
