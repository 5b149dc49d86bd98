"""Helpers for tests that run the project's command-line entry points or compose their
configs."""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def run_module(module: str, *args: str, cwd: Path, env=None) -> subprocess.CompletedProcess:
    """`python -m module args...` with this repository importable, output captured."""
    return _run(["-m", module, *args], cwd, env)


def run_script(script: Path, *args: str, cwd: Path, env=None) -> subprocess.CompletedProcess:
    """`python script args...` with this repository importable, output captured."""
    return _run([str(script), *args], cwd, env)


def compose_config(name: str, *overrides: str):
    """configs/<name>.yaml composed with `overrides`, as its entry point composes it."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(REPO / "configs"), version_base="1.3"):
        return compose(name, overrides=list(overrides))


def pipeline_spec(*overrides: str):
    """The PipelineSpec `python -m pipeline` builds from configs/pipeline.yaml and overrides."""
    from pipeline.scene import PipelineSpec

    return PipelineSpec.from_config(compose_config("pipeline", *overrides))


def _run(args, cwd, env) -> subprocess.CompletedProcess:
    env = (env or os.environ) | {"PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)
