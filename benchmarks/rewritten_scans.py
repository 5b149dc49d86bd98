"""What the benchmarks that rewrite the real scans (`mixed_pixels`, `world_frame`, `sparse_scans`)
share: their command line (`--manifest`, `--out`, their own options), each cloud rewritten into a
manifest of the same labelled rows (evaluation.labels.derive_manifest), and last the
`evaluate.py` command that scores them."""

import argparse
import sys
from pathlib import Path

from evaluation.labels import derive_manifest
from shapes import InputError

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "real" / "manifest.csv"


def rewrite_main(doc: str, name: str, options: dict, writer, suffix: str | None = None) -> None:
    """Parse `--manifest`, `--out` (default outputs/`name`) and `options` ({flag: add_argument's
    keywords}), then rewrite every cloud with `writer(args)`, the function (source, target) ->
    message; an InputError (a bad option, which `writer` checks, or a bad cloud) exits with one
    line."""
    parser = argparse.ArgumentParser(description=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--manifest", type=Path, default=REAL)
    parser.add_argument("--out", type=Path, default=Path("outputs") / name)
    for flag, keywords in options.items():
        parser.add_argument(flag, **keywords)
    args = parser.parse_args()
    try:
        manifest = derive_manifest(args.manifest, args.out, writer(args), suffix)
    except InputError as error:
        sys.exit(f"error: {error}")
    print(f"python evaluate.py real={manifest}")
