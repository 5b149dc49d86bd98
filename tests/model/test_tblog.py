import pytest
from tensorboardX import SummaryWriter

from model.tblog import read_scalars
from shapes import InputError


def test_scalars_come_back_as_written_even_from_a_truncated_file(tmp_path):
    with SummaryWriter(str(tmp_path)) as writer:
        for step in range(5):
            writer.add_scalar("train/loss", 1.0 / (step + 1), step)
        writer.add_scalar("val/accuracy", 0.5, 4)
    scalars = read_scalars(tmp_path)
    assert [s for s, _ in scalars["train/loss"]] == [0, 1, 2, 3, 4]
    assert scalars["train/loss"][3][1] == pytest.approx(0.25)
    assert scalars["val/accuracy"] == [(4, 0.5)]
    (path,) = tmp_path.glob("events.out.tfevents.*")
    path.write_bytes(path.read_bytes()[:-7])  # a run killed while writing
    assert len(read_scalars(tmp_path)["train/loss"]) == 5
    with pytest.raises(InputError, match="no TensorBoard event files"):
        read_scalars(tmp_path / "missing")
