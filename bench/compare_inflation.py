#!/usr/bin/env python3
"""Compares how often Q inflates in two sets of training runs, e.g. gladius against the PyTorch
reference (bench/pytorch_training_reference.py), and whether the two are distinguishable.

    bench/compare_inflation.py A.csv B.csv [--threshold 0] [--alpha 0.05] [--labels gl,ref]

Each CSV has one row per run per logged iteration with columns iteration, seed and mean_q
(others, such as gladius's replica or eval_return, are used when present and otherwise
ignored); a run is one (replica, seed). A run inflates when its mean_q exceeds the threshold:
with the default 0, for tasks whose rewards are all <= 0, where no soft Q-value can be positive.
For each source and logged iteration it prints the runs, the share inflating, the mean and
quartiles of mean_q (and of eval_return where evaluated); at each source's final iteration,
Fisher's exact test on the inflation counts and a test of the final mean_q distributions
(Mann-Whitney U and Kolmogorov-Smirnov with scipy, else a numpy permutation test of the means).
"""
import argparse
import csv
import math
import sys

import numpy as np


def fail(message):
    sys.exit(f"compare_inflation.py: {message}")


def read_runs(path):
    """{iteration: {run: (mean_q, eval_return or nan)}} from one metrics CSV."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: cannot be read ({e.strerror})")
    if not rows:
        fail(f"{path}: holds no data rows")
    missing = [c for c in ("iteration", "seed", "mean_q") if c not in rows[0]]
    if missing:
        fail(f"{path}: has no {', '.join(missing)} column (found {', '.join(rows[0])}); pass a "
             "gladius metrics.csv or a pytorch_training_reference.py CSV")
    out = {}
    for line, row in enumerate(rows, start=2):
        try:
            it = int(row["iteration"])
            run = (row.get("replica", ""), row["seed"])
            q = float(row["mean_q"])
            ret = float(row["eval_return"]) if row.get("eval_return") else math.nan
        except (TypeError, ValueError):
            fail(f"{path}: line {line}: iteration, mean_q or eval_return is not a number")
        out.setdefault(it, {})[run] = (q, ret)
    return out


def describe(values):
    if len(values) == 0:
        return "-"
    q1, q2, q3 = np.percentile(values, [25, 50, 75])
    return f"{np.mean(values):10.4g} [{q1:.4g}, {q2:.4g}, {q3:.4g}]"


def print_source(label, runs, threshold):
    print(f"{label}: iteration, runs, share with mean_q > {threshold:g}, "
          "mean_q mean [quartiles], eval_return mean [quartiles]")
    for it in sorted(runs):
        q = np.array([v[0] for v in runs[it].values()])
        ret = np.array([v[1] for v in runs[it].values()])
        ret = ret[~np.isnan(ret)]
        print(f"  {it:8d} {len(q):4d} {np.mean(q > threshold):6.2f}  {describe(q)}  "
              f"{describe(ret) if len(ret) else ''}")


def fisher_exact(a, b, c, d):
    """Two-sided p of the 2x2 table [[a, b], [c, d]]: the hypergeometric probability of every
    table with these margins no likelier than the one observed."""
    row1, col1, n = a + b, a + c, a + b + c + d

    def prob(x):
        return math.comb(col1, x) * math.comb(n - col1, row1 - x) / math.comb(n, row1)

    observed = prob(a)
    low, high = max(0, row1 + col1 - n), min(row1, col1)
    return min(1.0, sum(prob(x) for x in range(low, high + 1) if prob(x) <= observed * (1 + 1e-9)))


def permutation_p(x, y, rounds=20000, seed=0):
    """Two-sided p of |mean(x) - mean(y)| under random relabelling (plus-one corrected)."""
    rng = np.random.default_rng(seed)
    both, n = np.concatenate([x, y]), len(x)
    observed = abs(x.mean() - y.mean())
    hits = 0
    for _ in range(rounds):
        p = rng.permutation(both)
        hits += abs(p[:n].mean() - p[n:].mean()) >= observed - 1e-12
    return (hits + 1) / (rounds + 1)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("first")
    p.add_argument("second")
    p.add_argument("--threshold", type=float, default=0.0, help="mean_q above it: inflated")
    p.add_argument("--alpha", type=float, default=0.05, help="significance level")
    p.add_argument("--labels", help="two comma-separated names (default: the file names)")
    a = p.parse_args()
    labels = a.labels.split(",") if a.labels else [a.first, a.second]
    if len(labels) != 2:
        fail(f"--labels {a.labels!r}: expected two names separated by a comma")
    if not 0 < a.alpha < 1:
        fail(f"--alpha is {a.alpha}; it must lie in (0, 1)")
    sources = [read_runs(a.first), read_runs(a.second)]
    for label, runs in zip(labels, sources):
        print_source(label, runs, a.threshold)

    finals = [max(runs) for runs in sources]
    if finals[0] != finals[1]:
        print(f"note: the final iterations differ ({finals[0]} and {finals[1]}); comparing them")
    q = [np.array([v[0] for v in runs[it].values()]) for runs, it in zip(sources, finals)]
    up = [int((x > a.threshold).sum()) for x in q]
    print(f"final iteration: {labels[0]} {up[0]}/{len(q[0])} inflated, "
          f"{labels[1]} {up[1]}/{len(q[1])} inflated")
    tests = [("Fisher exact, inflation counts",
              fisher_exact(up[0], len(q[0]) - up[0], up[1], len(q[1]) - up[1]))]
    try:
        from scipy import stats
        tests.append(("Mann-Whitney U, final mean_q",
                      stats.mannwhitneyu(q[0], q[1], alternative="two-sided").pvalue))
        tests.append(("Kolmogorov-Smirnov, final mean_q", stats.ks_2samp(q[0], q[1]).pvalue))
    except ImportError:
        tests.append(("permutation test of the means, final mean_q", permutation_p(q[0], q[1])))
    for name, pv in tests:
        verdict = "distinguishable" if pv < a.alpha else "not distinguishable"
        print(f"  {name}: p = {pv:.4g} -> {verdict} at alpha {a.alpha:g}")
    if min(len(q[0]), len(q[1])) < 10:
        print("note: fewer than 10 runs on a side; only large differences can show")


if __name__ == "__main__":
    main()
