#!/usr/bin/env python3
"""How a trained Q network relates to what the dataset's own episodes earned.

For episodes drawn from a Minari dataset, compares Q(s, a) at the logged actions with the
discounted return-to-go that the rest of each logged episode earned (a Monte-Carlo estimate of
the behaviour policy's Q, without bootstrapping past a truncation). A soft Q* is at least the
behaviour's value plus its entropy bonus, and it should rank states as the returns do; the
Bellman residual r + gamma m V(s') - Q(s, a) has mean 0 at any fixed point, so its mean says how
far Q's common level is from one. Prints one JSON object:

    mean_q, mean_return_to_go, corr_q_return (Pearson, over the rows), mean_residual,
    rms_residual, greedy_equals_logged (share of rows whose greedy action is the logged one),
    action_spread (mean of max_a Q - min_a Q)

    python3 bench/q_against_returns.py --gladius build/gladius --checkpoint RUN_DIR \
        --dataset DATA_DIR [--replica 0] [--gamma 0.99] [--episodes 400]

Needs numpy and h5py. Q(s, .) and V(s) come from `gladius q` (the acting network, with the
replica's own temperature), so they are the values the trainer computes.
"""
import argparse
import io
import json
import pathlib
import subprocess
import sys
import tempfile

import h5py
import numpy as np


def q_and_v(gladius, checkpoint, replica, obs):
    """Q(s, .) (rows x actions) and V(s) of `gladius q` for the rows of `obs`."""
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "obs.csv"
        np.savetxt(path, obs, delimiter=",", fmt="%.9g")
        done = subprocess.run([gladius, "q", "--checkpoint", checkpoint, "--obs", str(path),
                               "--replica", str(replica)], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"gladius q failed: {done.stderr.strip()}")
    header = done.stdout.split("\n", 1)[0].split(",")
    table = np.loadtxt(io.StringIO(done.stdout), delimiter=",", skiprows=1, ndmin=2)
    q_columns = [i for i, name in enumerate(header) if name.startswith("q")]
    return table[:, q_columns], table[:, header.index("v")]


def read_rows(data_file, episodes, gamma, seed):
    with h5py.File(data_file, "r") as f:
        names = sorted(f.keys())
        rng = np.random.default_rng(seed)
        picked = rng.choice(len(names), size=min(episodes, len(names)), replace=False)
        parts = {k: [] for k in ("s", "a", "r", "s2", "m", "g")}
        for i in picked:
            e = f[names[i]]
            obs = e["observations"][:].astype(np.float64)
            r = e["rewards"][:].astype(np.float64)
            to_go = np.zeros_like(r)
            acc = 0.0
            for t in range(len(r) - 1, -1, -1):
                acc = r[t] + gamma * acc
                to_go[t] = acc
            parts["s"].append(obs[:-1])
            parts["s2"].append(obs[1:])
            parts["a"].append(e["actions"][:].astype(np.int64))
            parts["r"].append(r)
            parts["m"].append(1.0 - e["terminations"][:].astype(np.float64))
            parts["g"].append(to_go)
    return {k: np.concatenate(v) for k, v in parts.items()}


def add_checkpoint_arguments(p):
    """--gladius, --checkpoint, --dataset and --replica, which every tool here reads."""
    p.add_argument("--gladius", required=True, help="the gladius binary")
    p.add_argument("--checkpoint", required=True, help="checkpoint file or run folder")
    p.add_argument("--dataset", required=True, help="Minari dataset folder (holds data/)")
    p.add_argument("--replica", type=int, default=0)


def main_data_file(dataset):
    """The dataset folder's main_data.hdf5, or exit saying what --dataset must be."""
    data_file = pathlib.Path(dataset) / "data" / "main_data.hdf5"
    if not data_file.is_file():
        sys.exit(f"{data_file} not found: --dataset must be a Minari dataset folder")
    return data_file


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_checkpoint_arguments(p)
    p.add_argument("--gamma", type=float, default=0.99, help="the run's discount factor")
    p.add_argument("--episodes", type=int, default=400, help="episodes drawn from the dataset")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    d = read_rows(main_data_file(args.dataset), args.episodes, args.gamma, args.seed)
    rows = len(d["a"])
    q_all, v_all = q_and_v(args.gladius, args.checkpoint, args.replica,
                           np.concatenate([d["s"], d["s2"]]))
    q, v_next = q_all[:rows], v_all[rows:]
    q_logged = q[np.arange(rows), d["a"]]
    residual = d["r"] + args.gamma * d["m"] * v_next - q_logged
    print(json.dumps({
        "rows": int(rows),
        "mean_q": float(q_logged.mean()),
        "mean_return_to_go": float(d["g"].mean()),
        "corr_q_return": float(np.corrcoef(q_logged, d["g"])[0, 1]),
        "mean_residual": float(residual.mean()),
        "rms_residual": float(np.sqrt((residual ** 2).mean())),
        "greedy_equals_logged": float((q.argmax(axis=1) == d["a"]).mean()),
        "action_spread": float((q.max(axis=1) - q.min(axis=1)).mean()),
    }))


if __name__ == "__main__":
    main()
