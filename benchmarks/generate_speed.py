"""Wall time of `python -m shapes.generate` on the thesis dataset (4100 shapes), whole process.

    python -m benchmarks.generate_speed [--repeat 3] [--workers 0] [extra Hydra overrides...]

The last line is `shapes=N workers=W wall_s_median=X wall_s_min=Y shapes_per_s=Z`.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import yaml

from pipeline import checks
from shapes import InputError


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workers", type=int, default=0, help="0: one per core")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for shapes.generate")
    args = parser.parse_args()
    try:
        checks.count("--repeat", args.repeat)
        checks.count("--workers", args.workers, least=0)
    except InputError as error:
        sys.exit(f"error: {error}")
    walls = []
    for run in range(args.repeat):
        with tempfile.TemporaryDirectory() as out:
            started = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "shapes.generate", f"out={out}",
                                   f"workers={args.workers}", *args.overrides],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            walls.append(time.perf_counter() - started)
            if done.returncode:  # its own one-line error, or Hydra's last line
                sys.exit(done.stderr.strip().splitlines()[-1] if done.stderr.strip()
                         else f"error: shapes.generate exited with {done.returncode}")
            with open(os.path.join(out, "dataset.yaml")) as record:
                total = sum(yaml.safe_load(record)["splits"].values())
        print(f"run {run + 1}: {walls[-1]:.2f} s")
    workers = args.workers or len(os.sched_getaffinity(0))
    median = statistics.median(walls)
    print(f"shapes={total} workers={workers} wall_s_median={median:.2f} "
          f"wall_s_min={min(walls):.2f} shapes_per_s={total / median:.0f}")


if __name__ == "__main__":
    main()
