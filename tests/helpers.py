"""Helpers for tests that run the project's command-line entry points."""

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


def _run(args, cwd, env) -> subprocess.CompletedProcess:
    env = (env or os.environ) | {"PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)
