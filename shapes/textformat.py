"""The thesis' text format: one grid per `.txt` file, every element of the s^3 matrix in order.

Elements are written in C order (x slowest, z fastest), one matrix row of s values per line. The
reader accepts any whitespace layout holding exactly s^3 zeros and ones. A dataset in this format
is a folder per class, named after the class, holding one file per grid:

    python -m shapes.textformat export DATA/train.npz DIR    # DIR/cube/000000.txt, ...
    python -m shapes.textformat import DIR OUT.npz            # back to voxels, labels, classes
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from shapes import CLASSES, InputError
from shapes.atomic import atomic_path


def write_grid(path, grid: np.ndarray) -> None:
    """Write one cubic 0/1 grid to `path` (atomically)."""
    grid = np.asarray(grid)
    if grid.ndim != 3 or len(set(grid.shape)) != 1:
        raise InputError(f"expected a cubic grid, got shape {grid.shape}")
    rows = grid.astype(np.uint8).reshape(-1, grid.shape[2])
    with atomic_path(path) as tmp:
        np.savetxt(tmp, rows, fmt="%d", delimiter=" ")


def read_grid(path) -> np.ndarray:
    """Read one grid written by `write_grid` or by the thesis' generator: uint8, s x s x s."""
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read grid file {path}: {error}") from None
    values = text.split()
    if not set(values) <= {"0", "1"}:
        raise InputError(f"{path}: a grid file holds only 0 and 1, separated by whitespace")
    size = round(len(values) ** (1 / 3))
    if size**3 != len(values) or not values:
        raise InputError(f"{path}: {len(values)} values is not the size of a cubic grid")
    return (np.array(values) == "1").astype(np.uint8).reshape(size, size, size)


def export_split(voxels: np.ndarray, labels: np.ndarray, folder, classes=CLASSES) -> int:
    """Write grid i to folder/CLASS/{i:06d}.txt; returns how many were written."""
    folder = Path(folder)
    for index, (grid, label) in enumerate(zip(voxels, labels, strict=True)):
        class_folder = folder / classes[label]
        class_folder.mkdir(parents=True, exist_ok=True)
        write_grid(class_folder / f"{index:06d}.txt", grid)
    return len(voxels)


def import_folder(folder, classes=CLASSES) -> tuple[np.ndarray, np.ndarray]:
    """voxels (N x s x s x s) and labels of every folder/CLASS/*.txt, in index order."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder} is not a folder")
    unknown = sorted(p.name for p in folder.iterdir() if p.is_dir() and p.name not in classes)
    if unknown:
        raise InputError(f"{folder}: folder {unknown[0]!r} is not a class "
                         f"(known: {', '.join(classes)})")
    files = sorted(((path.name, classes.index(path.parent.name), path)
                    for path in folder.glob("*/*.txt")), key=lambda item: item[0])
    if not files:
        raise InputError(f"{folder} holds no CLASS/*.txt grid files")
    grids = [read_grid(path) for _, _, path in files]
    if len({g.shape for g in grids}) != 1:
        raise InputError(f"{folder}: the grids are not all of one size")
    return np.stack(grids), np.array([label for _, label, _ in files], dtype=np.int64)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m shapes.textformat", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    export = commands.add_parser("export", help="a split's .npz to a folder of .txt grids")
    export.add_argument("split", type=Path)
    export.add_argument("folder", type=Path)
    to_npz = commands.add_parser("import", help="a folder of .txt grids to a split's .npz")
    to_npz.add_argument("folder", type=Path)
    to_npz.add_argument("split", type=Path)
    args = parser.parse_args(argv)
    try:
        if args.command == "export":
            with np.load(args.split, allow_pickle=False) as data:
                count = export_split(data["voxels"], data["labels"], args.folder,
                                     tuple(data["classes"]))
            print(f"wrote {count} grids to {args.folder}")
        else:
            voxels, labels = import_folder(args.folder)
            with atomic_path(args.split) as tmp:
                np.savez_compressed(tmp, voxels=voxels, labels=labels, classes=np.array(CLASSES))
            print(f"wrote {len(voxels)} grids to {args.split}")
    except (InputError, OSError, KeyError, ValueError) as error:
        sys.exit(f"error: {error}")


if __name__ == "__main__":
    main()
