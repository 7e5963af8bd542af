#!/usr/bin/env python3
"""Plays LunarLander-v3 (or another gladius environment) greedily within the behaviour filter,
with Q averaged over one or more checkpoints (an ensemble of snapshots of one run) and the
behaviour network of another checkpoint. Prints one JSON object: the mean and std of the
returns, and the share of steps at which the filter changed the greedy action.

    python3 bench/snapshot_ensemble.py --q RUN/checkpoint-27500.gckpt RUN/checkpoint-30000.gckpt \
        --behavior RUN/checkpoint-30000.gckpt [--replica 1] [--tau 0.3] [--episodes 100] [--seed 1000]

One checkpoint for both reproduces `gladius eval --support-filter TAU` on the same seeds. Needs
the gladius Python package (with gymnasium), numpy and h5py (for support_filter.py, whose
admission rule it shares). Episode k starts from reset(seed + k).
"""
import argparse
import json

import numpy as np

import gladius
from support_filter import filtered_actions


def forward(layers, x):
    """The ReLU MLP of `layers` (pairs of W (out, in) and b) on the rows of x."""
    for i, (w, b) in enumerate(layers):
        x = x @ w.T + b
        if i + 1 < len(layers):
            x = np.maximum(x, 0.0)
    return x


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--q", required=True, nargs="+", help="checkpoints whose Q networks are averaged")
    p.add_argument("--behavior", required=True, help="checkpoint whose behaviour network filters")
    p.add_argument("--env", default="LunarLander-v3")
    p.add_argument("--replica", type=int, default=0)
    p.add_argument("--tau", type=float, default=0.3)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=1000)
    a = p.parse_args()
    if not 0.0 <= a.tau <= 1.0:
        p.error(f"--tau must lie in [0, 1], got {a.tau}")
    q_nets = [gladius.load(c).layers(a.replica, "q") for c in a.q]
    behavior = gladius.load(a.behavior)
    if "behavior" not in behavior.network_names:
        p.error(f"{a.behavior} holds no behaviour network (trained without --support-filter)")
    beh_net = behavior.layers(a.replica, "behavior")
    env = gladius.make_env(a.env)
    returns, changed, steps = [], 0, 0
    for k in range(a.episodes):
        obs, _ = env.reset(seed=a.seed + k)
        done, total = False, 0.0
        while not done:
            x = np.asarray(obs, dtype=np.float32)[None, :]
            q = np.mean([forward(net, x)[0] for net in q_nets], axis=0)
            logits = forward(beh_net, x)
            chosen, differs = filtered_actions(q[None, :], np.exp(logits - logits.max()), a.tau)
            action = int(chosen[0])
            changed += int(differs[0])
            steps += 1
            obs, reward, terminated, truncated, _ = env.step(action)
            total += reward
            done = terminated or truncated
        returns.append(total)
    print(json.dumps({"q": a.q, "behavior": a.behavior, "replica": a.replica, "tau": a.tau,
                      "episodes": a.episodes, "mean": round(float(np.mean(returns)), 2),
                      "std": round(float(np.std(returns)), 2),
                      "filter_changed": round(changed / max(1, steps), 4)}))


if __name__ == "__main__":
    main()
