#!/usr/bin/env python3
"""Summarises a folder of `gladius train` runs whose replicas form grids (bench/stabiliser_sweep.sh).

    python3 bench/sweep_summary.py DIR [--last 5]

For every run folder DIR/<name>/metrics.csv it groups the replicas by their settings (every
per-replica column but seed) and prints, per setting: the seeds, the final return (per seed the
mean of its last --last evaluations, then mean and std over seeds), the worst seed, how many
seeds ended above the dataset's mean return (read from DIR/<env>-collect.log when present), the
final mean Q and largest |Q|, the final TD and bias-correction terms and the share of negative
descent rows. Settings are sorted by final return.
"""
import argparse
import csv
import math
import os
import re
import statistics
import sys

SETTING = ["lr_q", "lr_xi", "lambda", "debias_weight", "huber", "abs_residual", "grad_clip",
           "weight_decay", "lr_decay", "init_bias", "average_q"]


def dataset_mean(root, env):
    path = os.path.join(root, f"{env}-collect.log")
    if not os.path.exists(path):
        return None
    m = re.search(r"mean episode return\s+(-?[0-9.]+)", open(path).read())
    return float(m.group(1)) if m else None


def summarise(root, name, last):
    path = os.path.join(root, name, "metrics.csv")
    rows = list(csv.DictReader(open(path)))
    if not rows:
        return None, []
    env = None
    log = os.path.join(root, name + ".log")
    if os.path.exists(log):
        m = re.search(r"(CartPole-v1|Acrobot-v1|LunarLander-v3)", open(log).read())
        env = m.group(1) if m else None
    groups = {}
    for r in rows:
        key = tuple((k, r.get(k, "")) for k in SETTING)
        groups.setdefault(key, {}).setdefault(r["seed"], []).append(r)
    # Only the settings that vary within this run name its groups.
    varying = {k for k in SETTING if len({dict(key)[k] for key in groups}) > 1}
    out = []
    for key, seeds in groups.items():
        finals, mean_q, max_q, td, debias, neg, its = [], [], [], [], [], [], []
        for seed, rs in seeds.items():
            evals = [float(r["eval_return"]) for r in rs if r["eval_return"] != ""]
            if evals:
                finals.append(statistics.fmean(evals[-last:]))
            end = rs[-1]
            its.append(int(end["iteration"]))
            mean_q.append(float(end["mean_q"]))
            for lst, col in ((max_q, "max_abs_q"), (td, "td_term"), (debias, "debias_term"),
                             (neg, "negative_rows")):
                if end.get(col, "") != "":
                    lst.append(float(end[col]))
        out.append({
            "setting": ", ".join(f"{k}={v}" for k, v in key if k in varying) or "(one setting)",
            "finals": finals,
            "mean": statistics.fmean(finals) if finals else float("nan"),
            "std": statistics.pstdev(finals) if len(finals) > 1 else 0.0,
            "worst": min(finals) if finals else float("nan"),
            "mean_q": statistics.fmean(mean_q),
            "max_q": max(max_q) if max_q else float("nan"),
            "td": statistics.fmean(td) if td else float("nan"),
            "debias": statistics.fmean(debias) if debias else float("nan"),
            "neg": statistics.fmean(neg) if neg else float("nan"),
            "iteration": min(its),
        })
    out.sort(key=lambda g: -g["mean"] if not math.isnan(g["mean"]) else math.inf)
    return env, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--last", type=int, default=5)
    a = ap.parse_args()
    for name in sorted(os.listdir(a.dir)):
        if not os.path.exists(os.path.join(a.dir, name, "metrics.csv")):
            continue
        env, groups = summarise(a.dir, name, a.last)
        if not groups:
            continue
        base = dataset_mean(a.dir, env) if env else None
        print(f"\n### {name} ({env}; dataset mean {base})\n")
        print("| setting | iters | final mean ± std | worst seed | seeds > dataset | mean Q | "
              "max abs Q | TD term | debias term | negative rows |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for g in groups:
            above = (f"{sum(f > base for f in g['finals'])}/{len(g['finals'])}"
                     if base is not None else "?")
            print(f"| {g['setting']} | {g['iteration']} | {g['mean']:.1f} ± {g['std']:.1f} | "
                  f"{g['worst']:.1f} | {above} | {g['mean_q']:.2f} | {g['max_q']:.1f} | "
                  f"{g['td']:.4f} | {g['debias']:.4f} | {g['neg']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
