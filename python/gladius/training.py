"""gladius.train: one run of `gladius train` from Python.

Every keyword argument is a flag of `gladius train` with its dashes written as underscores
(``lr_q=3e-4`` is ``--lr-q 3e-4``, ``lambda_`` is ``--lambda``, since ``lambda`` is a Python
keyword). The values go to the driver's own parser, so they mean exactly what the flags mean:
the settings layer as on the command line (library defaults, the paper's for the dataset's
environment, ``preset``, ``config=FILE.toml``, then the keywords), lists make replica grids,
and the run writes its folder (run.json, metrics, checkpoints) as the driver does.
"""

import difflib
import json
import math
import numbers
import os
import re
import tempfile
from pathlib import Path

from . import _gladius
from .datasets import dataset_path

# Keys that train() takes as its own parameters rather than through **hyper.
_OWN_PARAMETERS = ("dataset", "out", "resume", "env", "algo", "backend", "seeds")


def _flags():
    return {name: (takes_value, text) for name, takes_value, text in _gladius.train_flags()}


def _key_of_flag(flag):
    return "lambda_" if flag == "lambda" else flag.replace("-", "_")


def train_keys():
    """The keyword arguments train() passes to `gladius train`, with each flag's help text."""
    return {
        _key_of_flag(flag): text for flag, (_, text) in _flags().items()
        if flag not in _OWN_PARAMETERS
    }


def _text(key, value):
    """A keyword's value as the flag's text: lists comma-joined, booleans 1/0."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{key}={value!r}: the value must be finite")
        return repr(value)
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else list(value)
        if not isinstance(items, list):  # a numpy scalar
            return _text(key, items)
        if key == "hidden" and not items:
            return "none"
        return ",".join(_text(key, item) for item in items)
    raise ValueError(f"{key}={value!r}: expected a number, a string or a list of numbers")


def _hyper_args(hyper):
    flags = _flags()
    known = sorted(train_keys())
    args = []
    for key, value in hyper.items():
        flag = "lambda" if key in ("lambda_", "lambda") else key.replace("_", "-")
        if "-" in key or flag not in flags or flag in _OWN_PARAMETERS:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(
                f"unknown hyper-parameter {key!r}{hint}; gladius.train takes the flags of "
                f"`gladius train` with underscores for dashes: {', '.join(known)}"
            )
        if value is None:
            continue
        takes_value = flags[flag][0]
        if not takes_value:
            if not isinstance(value, bool):
                raise ValueError(f"{key}={value!r}: {key} is a switch; pass True or False")
            if value:
                args.append("--" + flag)
            continue
        args += ["--" + flag, _text(key, value)]
    return args


def _default_backend():
    return "cuda" if _gladius.cuda_available() else "cpu"


_CHECKPOINT = re.compile(r"checkpoint-(\d+)\.gckpt$")


class Run:
    """A finished run: its folder, the metrics of its log points, and its settings.

    ``metrics`` maps each quantity of the metrics file to a numpy array: ``iteration``,
    ``it_per_s`` and ``elapsed_s`` of shape (intervals,); ``descent_loss``, ``ascent_loss``,
    ``mean_q``, Off-GLADIUS's diagnostics (``td_term``, ``debias_term``, ``negative_rows``,
    ``max_abs_q``, ``q_grad_norm``, ``xi_grad_norm``) and ``eval_return``, ``eval_std`` of shape
    (intervals, replicas), NaN where the file's field is empty; for Off-GLADIUS also
    ``greedy_share`` of shape (intervals, replicas, actions). A resumed run's metrics are those
    of the intervals that call trained.
    """

    def __init__(self, folder, metrics):
        self.dir = Path(folder)
        self.metrics = metrics
        with open(self.dir / "run.json", encoding="utf-8") as f:
            self.record = json.load(f)

    @property
    def replicas(self):
        """Each replica's settings (seed, lr_q, lr_xi, lambda, the stabilisers), in order."""
        return self.record["config"]["replicas"]

    @property
    def checkpoint(self):
        """The run's latest checkpoint file."""
        found = [
            (int(m.group(1)), p) for p in self.dir.iterdir() if (m := _CHECKPOINT.match(p.name))
        ]
        if not found:
            raise FileNotFoundError(f"{self.dir} holds no checkpoint")
        return max(found)[1]

    def load(self):
        """The trained networks of the latest checkpoint (gladius.load)."""
        from .model import load

        return load(self.checkpoint)

    def __repr__(self):
        n = len(self.metrics.get("iteration", ()))
        return f"Run({str(self.dir)!r}, {n} log points, {len(self.replicas)} replicas)"


def train(
    dataset,
    env=None,
    algo="off-gladius",
    backend=None,
    seeds=5,
    *,
    out=None,
    callback=None,
    verbose=True,
    **hyper,
):
    """Trains `algo` on `dataset` and returns the Run.

    dataset: a path (the dataset folder, its data/ folder or main_data.hdf5), a Minari dataset
        id resolved under MINARI_DATASETS_PATH (default ~/.minari/datasets), or a
        minari.MinariDataset.
    env: evaluate every replica's policy in this environment ("CartPole-v1", "Acrobot-v1",
        "LunarLander-v3") every ``eval_every`` iterations; None: no evaluation.
    algo: "off-gladius", "cql" or "optidice".
    backend: "cuda" or "cpu"; None: CUDA when this build has it and a GPU is usable.
    seeds: replicas trained together, seeds ``seed``, ``seed + 1``, ...
    out: the run folder; None makes a new one under the system's temporary folder (kept).
    callback: called after every log point with that point's metrics (scalars and per-replica
        arrays, the keys of Run.metrics); an exception it raises stops the run with a
        checkpoint and propagates.
    verbose: print the driver's progress lines to sys.stdout.
    **hyper: any other flag of `gladius train` (see train_keys()); an unknown key raises
        ValueError naming it.

    Ctrl-C (KeyboardInterrupt) stops the run within 50 iterations, with a checkpoint in `out`,
    and raises KeyboardInterrupt; gladius.resume(out) continues it.
    """
    args = ["--dataset", dataset_path(dataset)]
    args += ["--algo", algo, "--backend", backend or _default_backend()]
    args += ["--seeds", _text("seeds", seeds)]
    if env is not None:
        args += ["--env", env]
    args += _hyper_args(hyper)
    made_out = out is None
    if made_out:
        out = tempfile.mkdtemp(prefix="gladius-run-")
    try:
        metrics = _gladius.train(args + ["--out", os.fspath(out)], callback, verbose)
    except BaseException:
        if made_out and not any(os.scandir(out)):
            os.rmdir(out)  # refused before anything was written: leave no empty folder behind
        raise
    return Run(out, metrics)


def resume(folder, *, iterations=None, callback=None, verbose=True):
    """Continues the run in `folder` from its latest checkpoint (`gladius train --resume`).

    With `iterations`, the run (finished or not) trains on to that iteration
    (`--resume DIR --iters N`)."""
    args = ["--resume", os.fspath(folder)]
    if iterations is not None:
        args += ["--iters", str(int(iterations))]
    metrics = _gladius.train(args, callback, verbose)
    return Run(folder, metrics)
