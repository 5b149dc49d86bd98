"""A configuration Hydra refuses, reported by the entry points as one line."""

import pytest
from hydra.errors import HydraException

from shapes.errors import config_error_line, run_entry_point
from tests.helpers import compose_config


def _refusal(*overrides: str) -> Exception:
    with pytest.raises(Exception) as refused:
        compose_config("train", *overrides)
    return refused.value


def test_an_unknown_group_option_lists_the_known_ones_on_one_line():
    line = config_error_line(_refusal("model=dgcnn"))
    assert line.startswith("In 'train': Could not find 'model/dgcnn'; Available options in "
                           "'model': ")
    assert "thesis, " in line and "search path" not in line and "\n" not in line


def test_an_unknown_key_says_how_to_add_it():
    assert config_error_line(_refusal("train.typo=1")) == (
        "Could not override 'train.typo'; To append to your config use +train.typo=1; "
        "Key 'typo' is not in struct")


def test_a_key_the_message_does_not_name_is_added():
    with pytest.raises(Exception) as refused:
        compose_config("train", "seed=${nope}").seed  # noqa: B018 (resolving raises)
    assert config_error_line(refused.value) == "Interpolation key 'nope' not found (at seed)"


def _refused_main():
    raise HydraException("Could not find 'model/x'\n\nConfig search path:\n\tprovider=main")


def test_the_entry_point_exits_with_the_line(monkeypatch):
    monkeypatch.setenv("HYDRA_FULL_ERROR", "0")
    with pytest.raises(SystemExit) as exit_:
        run_entry_point(_refused_main)
    assert exit_.value.code == "error: Could not find 'model/x'"


def test_hydra_full_error_keeps_the_whole_error(monkeypatch):
    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")
    with pytest.raises(HydraException, match="Config search path"):
        run_entry_point(_refused_main)


def test_an_error_of_the_code_is_not_reworded(monkeypatch):
    monkeypatch.setenv("HYDRA_FULL_ERROR", "0")
    with pytest.raises(ZeroDivisionError):
        run_entry_point(lambda: 1 / 0)
