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
        --dataset DATA_DIR [--replica 0] [--network q] [--lambda 0.1] [--gamma 0.99] \
        [--episodes 400]

Needs numpy and h5py. The network is exported with `gladius export --format npz`.
"""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile

import h5py
import numpy as np


def load_mlp(npz_path):
    """The layers of an exported MLP, in order: [(weight, bias), ...], ReLU between them."""
    z = np.load(npz_path)
    indices = sorted({int(k.split(".")[0]) for k in z.files})
    return [(z[f"{i}.weight"].astype(np.float64), z[f"{i}.bias"].astype(np.float64))
            for i in indices]


def forward(layers, x):
    for i, (w, b) in enumerate(layers):
        x = x @ w.T + b
        if i + 1 < len(layers):
            x = np.maximum(x, 0.0)
    return x


def soft_value(q, lam):
    top = q.max(axis=1, keepdims=True)
    return top[:, 0] + lam * np.log(np.exp((q - top) / lam).sum(axis=1))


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


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--gladius", required=True, help="the gladius binary")
    p.add_argument("--checkpoint", required=True, help="checkpoint file or run folder")
    p.add_argument("--dataset", required=True, help="Minari dataset folder (holds data/)")
    p.add_argument("--replica", type=int, default=0)
    p.add_argument("--network", default=None, help="as `gladius export --network`")
    p.add_argument("--lambda", dest="lam", type=float, required=True,
                   help="the replica's soft temperature")
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--episodes", type=int, default=400, help="episodes drawn from the dataset")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    if args.lam <= 0:
        sys.exit("--lambda must be > 0")
    data_file = pathlib.Path(args.dataset) / "data" / "main_data.hdf5"
    if not data_file.is_file():
        sys.exit(f"{data_file} not found: --dataset must be a Minari dataset folder")
    with tempfile.TemporaryDirectory() as tmp:
        npz = pathlib.Path(tmp) / "q.npz"
        cmd = [args.gladius, "export", "--checkpoint", args.checkpoint, "--format", "npz",
               "--out", str(npz), "--replica", str(args.replica)]
        if args.network:
            cmd += ["--network", args.network]
        done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if done.returncode != 0:
            sys.exit(f"gladius export failed: {done.stderr.strip()}")
        layers = load_mlp(npz)
    d = read_rows(data_file, args.episodes, args.gamma, args.seed)
    q = forward(layers, d["s"])
    q_logged = q[np.arange(len(d["a"])), d["a"]]
    residual = d["r"] + args.gamma * d["m"] * soft_value(forward(layers, d["s2"]), args.lam) \
        - q_logged
    print(json.dumps({
        "rows": int(len(d["a"])),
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
