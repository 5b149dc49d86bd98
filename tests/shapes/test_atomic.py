"""shapes.atomic: a write either completes or leaves what was there; one writer per folder."""

import json

import numpy as np
import pytest

from shapes import InputError
from shapes.atomic import atomic_path, held_alone, replace_folder, write_json


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "a.json"
    write_json(target, {"x": 1})
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed")
    assert json.loads(target.read_text()) == {"x": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_json_is_strict(tmp_path):
    write_json(tmp_path / "m.json", {"nan": float("nan"), "array": np.array([1.5, np.inf])})
    assert json.loads((tmp_path / "m.json").read_text()) == {"nan": None, "array": [1.5, None]}


def test_a_folder_is_replaced_whole(tmp_path):
    target, staging = tmp_path / "out", tmp_path / ".out.new"
    target.mkdir()
    (target / "old").write_text("old")
    staging.mkdir()
    (staging / "new").write_text("new")
    replace_folder(staging, target)
    assert [p.name for p in target.iterdir()] == ["new"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    (tmp_path / ".again").mkdir()
    replace_folder(tmp_path / ".again", tmp_path / "fresh")  # nothing there before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fresh", "out"]


def test_a_folder_is_held_by_one_writer_at_a_time(tmp_path):
    with (held_alone(tmp_path / "run", "job"),
          pytest.raises(InputError, match=r"run is in use by another job \(one per folder\)"),
          held_alone(tmp_path / "run", "job")):
        pass
    with held_alone(tmp_path / "run", "job"):  # let go when the block ends
        pass
