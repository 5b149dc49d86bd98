import numpy as np
import pytest

from shapes import CLASSES, InputError
from shapes.textformat import export_split, import_folder, main, read_grid, write_grid


def test_a_grid_is_written_element_by_element_in_order(tmp_path):
    grid = np.zeros((8, 8, 8), dtype=np.uint8)
    grid[0, 0, 1] = grid[7, 7, 7] = 1
    write_grid(tmp_path / "g.txt", grid)
    values = (tmp_path / "g.txt").read_text().split()
    assert len(values) == 512
    assert [i for i, v in enumerate(values) if v == "1"] == [1, 511]
    assert np.array_equal(read_grid(tmp_path / "g.txt"), grid)


def test_any_whitespace_layout_is_read(tmp_path):
    grid = np.random.default_rng(0).integers(0, 2, (8, 8, 8)).astype(np.uint8)
    (tmp_path / "one_per_line.txt").write_text("\n".join(map(str, grid.ravel())) + "\n")
    assert np.array_equal(read_grid(tmp_path / "one_per_line.txt"), grid)


def test_a_split_round_trips_through_folders(small_spec, tmp_path):
    from shapes.dataset import generate

    split = generate(small_spec, workers=1)["val"]
    assert export_split(split.voxels, split.labels, tmp_path) == 12
    assert {p.name for p in tmp_path.iterdir()} <= set(CLASSES)
    voxels, labels = import_folder(tmp_path)
    assert np.array_equal(voxels, split.voxels) and np.array_equal(labels, split.labels)


def test_the_command_line_converts_both_ways(small_spec, tmp_path):
    from shapes.dataset import write_dataset

    write_dataset(small_spec, tmp_path / "data", workers=1)
    main(["export", str(tmp_path / "data" / "test.npz"), str(tmp_path / "txt")])
    main(["import", str(tmp_path / "txt"), str(tmp_path / "back.npz")])
    with np.load(tmp_path / "data" / "test.npz") as a, np.load(tmp_path / "back.npz") as b:
        assert np.array_equal(a["voxels"], b["voxels"]) and np.array_equal(a["labels"], b["labels"])


@pytest.mark.parametrize(("text", "message"), [
    ("0 1 2 0 0 0 0 0", "holds only 0 and 1"),
    ("0 1 0.5 0 0 0 0 0", "holds only 0 and 1"),
    ("0 1 0 1", "4 values is not the size of a cubic grid"),
    ("", "0 values"),
])
def test_malformed_grid_files_are_named(tmp_path, text, message):
    (tmp_path / "bad.txt").write_text(text)
    with pytest.raises(InputError, match=message):
        read_grid(tmp_path / "bad.txt")


def test_bad_folders_are_named(tmp_path):
    with pytest.raises(InputError, match="is not a folder"):
        import_folder(tmp_path / "missing")
    with pytest.raises(InputError, match="holds no CLASS"):
        import_folder(tmp_path)
    (tmp_path / "pyramid").mkdir()
    with pytest.raises(InputError, match="folder 'pyramid' is not a class"):
        import_folder(tmp_path)


def test_command_line_errors_are_one_line(tmp_path):
    with pytest.raises(SystemExit, match=r"error: .*missing"):
        main(["import", str(tmp_path / "missing"), str(tmp_path / "out.npz")])
    assert not (tmp_path / "out.npz").exists()
