"""examples/minari_to_pytorch.py runs as written (with fewer iterations) and its policy plays."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "minari_to_pytorch.py"


def test_the_minari_to_pytorch_example_runs(tmp_path):
    pytest.importorskip("torch", reason="torch is not installed: the example loads into it")
    env = dict(os.environ, MINARI_DATASETS_PATH=str(tmp_path), GLADIUS_EXAMPLE_ITERS="500")
    done = subprocess.run([sys.executable, str(EXAMPLE)], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    found = re.search(r"mean return ([0-9.]+) over 20 episodes", done.stdout)
    assert found, done.stdout
    assert float(found.group(1)) > 150, done.stdout
    assert (tmp_path / "cartpole" / "gladius-example-v0" / "data" / "main_data.hdf5").exists()
