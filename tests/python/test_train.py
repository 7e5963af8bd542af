"""gladius.train: its metrics against the run's own metrics file, the keywords against the
config `gladius train` records, the three forms of a dataset, and its refusals."""

import csv
import json
import math
import os
import re
import shutil

import numpy as np
import pytest

import gladius
from conftest import TINY


def read_metrics_csv(folder):
    with open(os.path.join(folder, "metrics.csv"), newline="") as f:
        return list(csv.DictReader(f))


def test_metrics_are_the_metrics_file_as_arrays(trained_run):
    m = trained_run.metrics
    np.testing.assert_array_equal(m["iteration"], [100, 200, 300, 400])
    for key in ("descent_loss", "ascent_loss", "mean_q", "td_term", "q_grad_norm", "eval_return"):
        assert m[key].shape == (4, 2), key
        assert m[key].dtype == np.float64, key
    assert m["greedy_share"].shape == (4, 2, 2)
    np.testing.assert_allclose(m["greedy_share"].sum(axis=2), 1.0, rtol=1e-12)
    assert m["it_per_s"].shape == (4,) and np.all(m["it_per_s"] > 0)
    assert np.all(np.diff(m["elapsed_s"]) > 0)

    rows = read_metrics_csv(trained_run.dir)
    assert len(rows) == 8  # 4 log points x 2 replicas
    for row in rows:
        t = m["iteration"].tolist().index(int(row["iteration"]))
        r = int(row["replica"])
        for key in ("descent_loss", "ascent_loss", "mean_q", "td_term", "debias_term",
                    "negative_rows", "max_abs_q", "q_grad_norm", "xi_grad_norm",
                    "eval_return", "eval_std"):
            # The file prints 6 significant digits: within half a unit of the 6th.
            assert m[key][t, r] == pytest.approx(float(row[key]), rel=1e-5, abs=1e-12), key
        for a in range(2):
            assert m["greedy_share"][t, r, a] == pytest.approx(float(row[f"greedy_a{a}"]))


def test_run_knows_its_folder_settings_and_checkpoint(trained_run, cartpole):
    assert [r["seed"] for r in trained_run.replicas] == [0, 1]
    assert trained_run.record["algo"] == "off-gladius"
    assert trained_run.record["transitions"] == cartpole.steps
    assert trained_run.record["config"]["hidden"] == [64, 64]
    assert trained_run.record["config"]["iterations"] == 400
    # The call is recorded as the flags its keywords became, with its start time.
    command = trained_run.record["command_line"]
    assert command[0] == "gladius.train" and "--iters" in command
    assert command[command.index("--iters") + 1] == "400"
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", trained_run.record["started_at"])
    assert trained_run.checkpoint.name == "checkpoint-400.gckpt"
    model = trained_run.load()
    assert model.iteration == 400 and model.replicas == 2


def test_callback_gets_every_log_point(cartpole, tmp_path):
    seen = []
    run = gladius.train(
        cartpole.path, backend="cpu", seeds=3, out=tmp_path, iters=60, verbose=False,
        callback=seen.append, **dict(TINY, log_every=20),
    )
    assert [p["iteration"] for p in seen] == [20, 40, 60]
    for t, point in enumerate(seen):
        assert point["descent_loss"].shape == (3,)
        assert point["greedy_share"].shape == (3, 2)
        np.testing.assert_array_equal(point["mean_q"], run.metrics["mean_q"][t])
        assert math.isnan(point["eval_return"][0])  # no env: no evaluation
        assert point["it_per_s"] == run.metrics["it_per_s"][t]


def test_keywords_reach_the_config_the_driver_records(cartpole, tmp_path):
    run = gladius.train(
        cartpole.path, backend="cpu", seeds=2, out=tmp_path, iters=3, log_every=1,
        gamma=0.9, batch=64, hidden=[16], xi_steps=2, lr_q=[1e-3, 3e-4], lambda_=0.5,
        preset="stable", huber=1.5, abs_residual=True, verbose=False,
    )
    config = run.record["config"]
    assert config["gamma"] == pytest.approx(0.9)
    assert config["batch"] == 64
    assert config["hidden"] == [16]
    assert config["xi_steps"] == 2
    assert run.record["preset"] == "stable"
    # --lr-q 0.001,0.0003 with --seeds 2: four replicas, the seed varying fastest.
    replicas = run.replicas
    assert [(r["lr_q"], r["seed"]) for r in replicas] == [
        (pytest.approx(1e-3), 0), (pytest.approx(1e-3), 1),
        (pytest.approx(3e-4), 0), (pytest.approx(3e-4), 1),
    ]
    for r in replicas:
        assert r["lambda"] == pytest.approx(0.5)
        assert r["huber"] == pytest.approx(1.5)
        assert r["abs_residual"] is True
        # The stable preset leaves CartPole-v1 at Algorithm 1 from 0 (docs/REPRODUCTION.md 2.3c).
        assert r["init_bias_from_data"] is False
    assert run.metrics["mean_q"].shape == (3, 4)
    assert run.load().hidden == [16]


def test_an_empty_hidden_list_is_a_linear_model(cartpole, tmp_path):
    run = gladius.train(cartpole.path, backend="cpu", seeds=1, out=tmp_path, iters=2,
                        log_every=1, hidden=[], batch=16, verbose=False)
    assert run.record["config"]["hidden"] == []
    assert len(run.load().layers()) == 1


def test_unknown_keyword_is_refused_naming_it(cartpole, tmp_path):
    with pytest.raises(ValueError, match=r"unknown hyper-parameter 'iterations' \(did you mean 'iters'\?\)"):
        gladius.train(cartpole.path, out=tmp_path / "a", iterations=10)
    with pytest.raises(ValueError, match="unknown hyper-parameter 'lr-q'"):
        gladius.train(cartpole.path, out=tmp_path / "b", **{"lr-q": 1e-3})
    with pytest.raises(ValueError, match="unknown hyper-parameter 'no_such_flag'"):
        gladius.train(cartpole.path, out=tmp_path / "c", no_such_flag=1)
    assert not any(tmp_path.iterdir())  # refused before any folder was made


def test_bad_values_are_refused_by_the_drivers_parser(cartpole, tmp_path):
    with pytest.raises(ValueError, match="--lr-q"):
        gladius.train(cartpole.path, backend="cpu", out=tmp_path / "a", lr_q=-1.0, verbose=False)
    with pytest.raises(ValueError, match="--preset"):
        gladius.train(cartpole.path, backend="cpu", out=tmp_path / "b", preset="fastest",
                      verbose=False)
    with pytest.raises(ValueError, match="force is a switch"):
        gladius.train(cartpole.path, backend="cpu", out=tmp_path / "c", force=1)
    with pytest.raises(ValueError, match="--algo"):
        gladius.train(cartpole.path, backend="cpu", out=tmp_path / "d", algo="dqn", verbose=False)
    with pytest.raises(ValueError, match="--cql-alpha"):
        gladius.train(cartpole.path, backend="cpu", out=tmp_path / "e", cql_alpha=2.0,
                      verbose=False)


def test_an_occupied_run_folder_needs_force(cartpole, tmp_path):
    gladius.train(cartpole.path, backend="cpu", seeds=1, out=tmp_path, iters=2, log_every=1,
                  verbose=False, **TINY)
    with pytest.raises(RuntimeError, match="already holds a run"):
        gladius.train(cartpole.path, backend="cpu", seeds=1, out=tmp_path, iters=2,
                      verbose=False, **TINY)
    run = gladius.train(cartpole.path, backend="cpu", seeds=1, out=tmp_path, iters=4,
                        log_every=2, force=True, verbose=False, **TINY)
    assert run.checkpoint.name == "checkpoint-4.gckpt"


def small_run(dataset, out, **extra):
    return gladius.train(dataset, backend="cpu", seeds=1, out=out, iters=2, log_every=1,
                         verbose=False, **TINY, **extra)


def test_a_dataset_is_a_path_a_minari_id_or_a_minari_dataset(cartpole, tmp_path, monkeypatch):
    expected = cartpole.steps
    by_path = small_run(cartpole.path, tmp_path / "path")
    by_pathlike = small_run(cartpole.root / cartpole.id, tmp_path / "pathlike")
    by_object = small_run(cartpole.dataset, tmp_path / "object")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(cartpole.root))
    by_id = small_run(cartpole.id, tmp_path / "id")
    for run in (by_path, by_pathlike, by_object, by_id):
        assert run.record["transitions"] == expected
    assert by_id.record["dataset"] == os.path.join(str(cartpole.root), cartpole.id)
    assert by_object.record["dataset"] == cartpole.dataset.spec.data_path
    # Same data, same seed: the same network.
    q = [run.load().layers()[0][0] for run in (by_path, by_pathlike, by_object, by_id)]
    for other in q[1:]:
        np.testing.assert_array_equal(q[0], other)


def test_without_minari_datasets_path_ids_resolve_under_home(cartpole, tmp_path, monkeypatch):
    home = tmp_path / "home"
    target = home / ".minari" / "datasets" / "cartpole" / "copied-v0"
    shutil.copytree(cartpole.root / cartpole.id, target)
    monkeypatch.delenv("MINARI_DATASETS_PATH", raising=False)
    monkeypatch.setenv("HOME", str(home))
    assert gladius.dataset_path("cartpole/copied-v0") == str(target)
    run = small_run("cartpole/copied-v0", tmp_path / "run")
    assert run.record["transitions"] == cartpole.steps


def test_a_missing_dataset_names_where_it_was_looked_for(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    with pytest.raises(FileNotFoundError, match=r"'cartpole/none-v0'.*" + str(tmp_path)):
        gladius.train("cartpole/none-v0", out=tmp_path / "run")
    with pytest.raises(TypeError, match="dataset must be"):
        gladius.train(42, out=tmp_path / "run2")


@pytest.mark.parametrize("algo", ["cql", "optidice"])
def test_baselines_train_and_leave_the_diagnostics_empty(cartpole, tmp_path, algo):
    run = gladius.train(cartpole.path, algo=algo, backend="cpu", seeds=2, out=tmp_path,
                        iters=4, log_every=2, verbose=False, hidden=[16], batch=32)
    assert run.record["algo"] == algo
    assert run.metrics["descent_loss"].shape == (2, 2)
    assert np.all(np.isfinite(run.metrics["descent_loss"]))
    assert np.all(np.isnan(run.metrics["td_term"]))
    assert "greedy_share" not in run.metrics
    assert run.load().algo == algo


def test_verbose_prints_the_drivers_progress_to_sys_stdout(cartpole, tmp_path, capsys):
    gladius.train(cartpole.path, backend="cpu", seeds=1, out=tmp_path, iters=4, log_every=2,
                  **TINY)
    printed = capsys.readouterr().out
    assert "training Off-GLADIUS on %d transitions" % cartpole.steps in printed
    assert "iteration 2  descent" in printed and "iteration 4  descent" in printed
    assert "wrote " + os.path.join(str(tmp_path), "checkpoint-4.gckpt") in printed


def test_resume_continues_a_stopped_run(cartpole, tmp_path):
    """A run stopped by its callback continues with gladius.resume to the checkpoint an
    uninterrupted run writes, byte for byte."""
    settings = dict(backend="cpu", seeds=2, iters=40, verbose=False, **dict(TINY, log_every=10))
    whole = gladius.train(cartpole.path, out=tmp_path / "whole", **settings)

    def stop_at_20(point):
        if point["iteration"] == 20:
            raise RuntimeError("stop at 20")

    with pytest.raises(RuntimeError, match="stop at 20"):
        gladius.train(cartpole.path, out=tmp_path / "cut", callback=stop_at_20, **settings)
    assert (tmp_path / "cut" / "checkpoint-20.gckpt").exists()
    assert not (tmp_path / "cut" / "checkpoint-30.gckpt").exists()
    resumed = gladius.resume(tmp_path / "cut", verbose=False)
    np.testing.assert_array_equal(resumed.metrics["iteration"], [30, 40])
    np.testing.assert_array_equal(resumed.metrics["mean_q"], whole.metrics["mean_q"][2:])
    assert (tmp_path / "cut" / "checkpoint-40.gckpt").read_bytes() == (
        tmp_path / "whole" / "checkpoint-40.gckpt"
    ).read_bytes()
    with open(tmp_path / "cut" / "run.json") as f:
        assert json.load(f)["config"] == whole.record["config"]


def test_resume_with_iterations_trains_a_finished_run_on(cartpole, tmp_path):
    """gladius.resume(folder, iterations=N) takes a finished run on to iteration N, ending
    where a run started with N iterations ends, byte for byte."""
    settings = dict(backend="cpu", seeds=2, verbose=False, **dict(TINY, log_every=10))
    whole = gladius.train(cartpole.path, out=tmp_path / "whole", iters=60, **settings)
    gladius.train(cartpole.path, out=tmp_path / "short", iters=40, **settings)
    extended = gladius.resume(tmp_path / "short", iterations=60, verbose=False)
    np.testing.assert_array_equal(extended.metrics["iteration"], [50, 60])
    np.testing.assert_array_equal(extended.metrics["mean_q"], whole.metrics["mean_q"][4:])
    assert (tmp_path / "short" / "checkpoint-60.gckpt").read_bytes() == (
        tmp_path / "whole" / "checkpoint-60.gckpt"
    ).read_bytes()
    with open(tmp_path / "short" / "run.json") as f:
        record = json.load(f)
    assert record["config"]["iterations"] == 60
    assert record["extended"][0]["from_iterations"] == 40


@pytest.mark.skipif(not gladius.cuda_available(),
                    reason="this build has no CUDA backend or no usable GPU is present")
def test_the_cuda_backend_trains_as_the_cpu_backend(cartpole, tmp_path):
    settings = dict(seeds=2, iters=40, verbose=False, **dict(TINY, log_every=10))
    cuda = gladius.train(cartpole.path, backend="cuda", out=tmp_path / "cuda", **settings)
    cpu = gladius.train(cartpole.path, backend="cpu", out=tmp_path / "cpu", **settings)
    assert cuda.record["backend"].startswith("cuda") and cpu.record["backend"].startswith("cpu")
    # The same batches and the same math; float32 sums in another order, which training
    # amplifies step by step: tight at the first log point, looser after.
    np.testing.assert_allclose(cuda.metrics["descent_loss"][0], cpu.metrics["descent_loss"][0],
                               rtol=1e-3)
    np.testing.assert_allclose(cuda.metrics["mean_q"], cpu.metrics["mean_q"], rtol=2e-2, atol=1e-3)
