"""Running the gladius driver from the tests: the binary is $GLADIUS_CLI, else `gladius` on PATH
(pip install . puts it there), else build/gladius in the repository."""

import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def gladius_path():
    return (os.environ.get("GLADIUS_CLI") or shutil.which("gladius")
            or str(REPO / "build" / "gladius"))


def gladius(*args, env=None, check=True):
    """Runs `gladius ARGS`; a non-zero exit fails the test unless check is False."""
    path = gladius_path()
    if not os.access(path, os.X_OK):
        pytest.fail(f"no gladius driver at {path}: build it, or set GLADIUS_CLI to it")
    result = subprocess.run([path, *map(str, args)], capture_output=True, text=True, env=env,
                            timeout=600)
    if check and result.returncode != 0:
        pytest.fail(f"gladius {' '.join(map(str, args))} failed:\n{result.stderr}")
    return result
