"""What `gladius train` leaves in its folder reads in the usual tools: metrics.csv in
numpy.genfromtxt(names=True) and pandas, metrics.jsonl in pandas, and run.json with the version,
the command line, the start time and floats as they were written (0.99, not
0.9900000095367432).

The gladius driver is found as tests/python/cli_runner.py says.
"""

import csv
import datetime
import json
import re
import subprocess

import numpy as np
import pandas as pd
import pytest

from cli_runner import gladius, gladius_path


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    data = tmp_path_factory.mktemp("data") / "cartpole"
    gladius("collect", "--env", "CartPole-v1", "--behavior", "heuristic:0.3", "--transitions",
            2000, "--random-transitions", 1000, "--out", data)
    return data


def train(dataset, out, *extra):
    """A short run that evaluates on some logged rows and not on others."""
    args = ["train", "--dataset", dataset, "--out", out, "--iters", 40, "--log-every", 5,
            "--hidden", 16, "--batch", 32, "--seeds", 2, "--lr-q", "3e-4,1e-3", "--env",
            "CartPole-v1", "--eval-every", 20, "--eval-episodes", 2, *extra]
    before = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    gladius(*args)
    after = datetime.datetime.now(datetime.timezone.utc)
    return [gladius_path(), *map(str, args)], before, after


def test_metrics_csv_loads_in_numpy_and_pandas(dataset, tmp_path):
    out = tmp_path / "run"
    train(dataset, out)
    path = out / "metrics.csv"
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    assert all(re.fullmatch(r"[a-z_][a-z0-9_]*", name) for name in header), header
    assert len(set(header)) == len(header)
    assert not lines[0].endswith(","), "no trailing comma after the last name"
    rows = list(csv.reader(lines))
    # A row without an evaluation ends in its two empty fields (eval_return, eval_std): ",,"
    # closes those fields, it does not open another column.
    assert {len(r) for r in rows} == {len(header)}, "every row has every column"
    assert len(rows) == 1 + 8 * 4  # 8 log points of 4 replicas (2 seeds x 2 learning rates)

    table = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert list(table.dtype.names) == header, "genfromtxt keeps every name as written"
    assert table.shape == (len(lines) - 1,)
    assert np.issubdtype(table["iteration"].dtype, np.integer)
    assert table["iteration"].max() == 40
    floats = np.genfromtxt(path, delimiter=",", names=True)
    assert np.all(np.isfinite(floats["descent_loss"]))
    evaluated = floats["iteration"] % 20 == 0
    assert np.all(np.isfinite(floats["eval_return"][evaluated]))
    assert np.all(np.isnan(floats["eval_return"][~evaluated])), "empty where not evaluated"

    frame = pd.read_csv(path)
    assert list(frame.columns) == header
    assert not any(str(c).startswith("Unnamed") for c in frame.columns)
    assert frame["lr_q"].dtype == np.float64
    assert sorted(frame["lr_q"].unique()) == pytest.approx([3e-4, 1e-3])
    assert frame["eval_return"].notna().sum() == evaluated.sum()


def test_metrics_jsonl_loads_in_pandas(dataset, tmp_path):
    out = tmp_path / "run"
    train(dataset, out, "--metrics-format", "jsonl")
    frame = pd.read_json(out / "metrics.jsonl", lines=True)
    assert frame["iteration"].max() == 40
    assert set(frame["replica"]) == {0, 1, 2, 3}


def test_run_json_records_the_invocation_readably(dataset, tmp_path):
    out = tmp_path / "run"
    argv, before, after = train(dataset, out, "--gamma", "0.99")
    text = (out / "run.json").read_text()
    record = json.loads(text)
    version = subprocess.run([gladius_path(), "--version"], capture_output=True, text=True).stdout.strip()
    assert record["gladius_version"] == version
    assert record["command_line"] == argv
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", record["started_at"])
    started = datetime.datetime.strptime(record["started_at"], "%Y-%m-%dT%H:%M:%SZ").replace(
        tzinfo=datetime.timezone.utc)
    assert before <= started <= after
    # Floats as they were given, not as float32 widened to double.
    assert '"gamma": 0.99' in text
    assert '"lr_q": 0.0003' in text and '"lr_q": 0.001' in text
    assert not re.search(r"\d\.\d{12,}", text), "a float printed with its widening's digits"
    config = record["config"]
    assert np.float32(config["gamma"]) == np.float32(0.99)
    assert config["replicas"][0]["lr_q"] == 0.0003
