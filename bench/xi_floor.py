#!/usr/bin/env python3
"""How well a network of xi's shape can fit m V(s') of a trained Q when nothing moves its target.

Reads Q(s', .) and V(s') of a checkpoint through `gladius q` on episodes drawn from a Minari
dataset, then trains a fresh ReLU MLP from s to one output per action on the regression target
m V(s') at the logged action (xi's ascent loss, with Q frozen) on 80% of the rows, with Adam, and
reports the mean squared error on the fitted rows and on the held-out 20% as the steps go. If
this stays near the xi error the run logged while training (its debias term / gamma^2), that
error is what xi's network can fit, not a lag behind a moving Q. Prints one JSON object:

    rows, target_variance, curve: [[steps, fitted-rows error, held-out error], ...], seconds

    python3 bench/xi_floor.py --gladius build/gladius --checkpoint RUN_DIR --dataset DATA_DIR \
        [--replica 0] [--hidden 128,128] [--lr 3e-3] [--steps 30000] [--episodes 1200]

Needs numpy, h5py and PyTorch (CPU is enough: one thread, a few minutes for 30k steps).
"""
import argparse
import json
import pathlib
import sys
import time

import numpy as np
import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from q_against_returns import (add_checkpoint_arguments, main_data_file, q_and_v,  # noqa: E402
                               read_rows)

REPORT_AT = (10, 100, 1000, 3000, 10000, 30000, 100000)


def make_net(obs_dim, hidden, actions, bias):
    layers, width = [], obs_dim
    for h in hidden:
        layers += [torch.nn.Linear(width, h), torch.nn.ReLU()]
        width = h
    layers.append(torch.nn.Linear(width, actions))
    net = torch.nn.Sequential(*layers)
    with torch.no_grad():
        net[-1].bias.fill_(bias)  # start at the target's mean, as --init-bias auto starts Q
    return net


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_checkpoint_arguments(p)
    p.add_argument("--hidden", default="128,128", help="xi's hidden widths")
    p.add_argument("--lr", type=float, default=3e-3, help="Adam step size")
    p.add_argument("--batch", type=int, default=1024)
    p.add_argument("--steps", type=int, default=30000)
    p.add_argument("--episodes", type=int, default=1200, help="episodes drawn from the dataset")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    hidden = [int(h) for h in args.hidden.split(",") if h]
    # gamma only shapes the return-to-go, which is not used here.
    d = read_rows(main_data_file(args.dataset), args.episodes, 0.99, args.seed)
    q_next, v_next = q_and_v(args.gladius, args.checkpoint, args.replica, d["s2"])
    target = d["m"] * v_next
    rows, actions = len(target), q_next.shape[1]
    order = np.random.default_rng(args.seed + 1).permutation(rows)
    fitted_rows = torch.tensor(order[: int(0.8 * rows)])
    held_out = torch.tensor(order[int(0.8 * rows):])

    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    s = torch.tensor(d["s"], dtype=torch.float32)
    a = torch.tensor(d["a"])[:, None]
    y = torch.tensor(target, dtype=torch.float32)
    net = make_net(s.shape[1], hidden, actions, float(target.mean()))
    opt = torch.optim.Adam(net.parameters(), lr=args.lr)

    def error(idx):
        with torch.no_grad():
            return float(((net(s[idx]).gather(1, a[idx])[:, 0] - y[idx]) ** 2).mean())

    curve, start = [], time.time()
    for step in range(1, args.steps + 1):
        b = fitted_rows[torch.randint(0, len(fitted_rows), (args.batch,))]
        loss = ((net(s[b]).gather(1, a[b])[:, 0] - y[b]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step in REPORT_AT or step == args.steps:
            curve.append([step, round(error(fitted_rows), 2), round(error(held_out), 2)])
    print(json.dumps({"rows": int(rows), "target_variance": float(target.var()), "curve": curve,
                      "seconds": round(time.time() - start)}))


if __name__ == "__main__":
    main()
