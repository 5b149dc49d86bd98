"""Every notebook runs top to bottom on small data, so none of them goes stale."""

import functools
import os

import nbformat
import pytest
from nbclient import NotebookClient

from tests.helpers import REPO

pytestmark = pytest.mark.slow  # each notebook runs in a kernel

NOTEBOOKS = sorted(p.name for p in (REPO / "notebooks").glob("*.ipynb"))
SMALL = {"VOXGRASP_SHAPES_PER_CLASS": "8"}


@functools.cache
def executed(name: str) -> nbformat.NotebookNode:
    notebook = nbformat.read(REPO / "notebooks" / name, as_version=4)
    saved = dict(os.environ)
    os.environ.update(SMALL, PYTHONPATH=os.pathsep.join([str(REPO), saved.get("PYTHONPATH", "")]))
    try:
        NotebookClient(notebook, timeout=300, kernel_name="python3",
                       resources={"metadata": {"path": str(REPO)}}).execute()
    finally:
        os.environ.clear()
        os.environ.update(saved)
    return notebook


def outputs(notebook) -> list:
    return [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_and_draws(name):
    found = outputs(executed(name))
    assert not [o for o in found if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in found)


def test_dataset_notebook_tabulates_occupancy_per_class():
    text = "".join(o.get("text", "") for o in outputs(executed("01_dataset.ipynb")))
    assert "32 shapes, grids of (30, 30, 30)" in text
    rows = {line.split()[0]: line.split()[1:] for line in text.splitlines() if line.strip()}
    for name in ("cube", "cylinder", "cone", "sphere", "all"):
        fill_percent = float(rows[name][0])
        assert 0.1 < fill_percent < 20
    assert "negative families: torus, bowl" in text and "corruption families: rim" in text
