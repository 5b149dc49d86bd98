"""The import graph: code flows one way, shapes <- model <- pipeline <- evaluation (and the grasp
simulation, graspsim) <- entry points. The pipeline runs without MuJoCo.

Every import in the project's source counts, those inside functions too.
"""

import ast

import pytest

from tests.helpers import REPO

LAYERS = {"shapes": 0, "model": 1, "pipeline": 2, "evaluation": 3, "graspsim": 3, "benchmarks": 4}
ENTRY_POINTS = {"train", "evaluate"}


def _imports(path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module


def _modules():
    for package in LAYERS:
        yield from sorted((REPO / package).rglob("*.py"))


@pytest.mark.parametrize("path", list(_modules()), ids=lambda p: str(p.relative_to(REPO)))
def test_imports_flow_one_way(path):
    package = path.relative_to(REPO).parts[0]
    for name in _imports(path):
        top = name.split(".")[0]
        assert top not in ENTRY_POINTS, f"{path.name} imports the entry point {name}"
        if top in LAYERS:
            assert LAYERS[top] <= LAYERS[package], f"{path.name} ({package}) imports {name}"
        if package == "pipeline":
            assert not name.startswith("model.training"), f"{path.name} imports training code"
            assert top != "mujoco", f"{path.name} imports MuJoCo"


def test_entry_points_stay_thin():
    for name in ENTRY_POINTS:
        tree = ast.parse((REPO / f"{name}.py").read_text())
        functions = [n for n in tree.body if isinstance(n, ast.FunctionDef)]
        assert len(functions) <= 2 and sum(n.end_lineno - n.lineno for n in functions) < 60
