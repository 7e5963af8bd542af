"""Learning curves of `gladius reproduce`, drawn like the paper's Figure 1.

    python3 plot_curves.py DIR

Reads DIR/curves.csv (env, algo, seed, iteration, eval_return) and DIR/results.csv (for each
environment its dataset mean return and solved threshold) and writes DIR/curves.png and
DIR/curves.svg: one panel per environment, per algorithm the mean evaluation return over seeds
with a +- one (population) standard deviation band, and horizontal lines at the dataset mean
return and the solved threshold. gladius embeds this file and writes it into DIR.
"""

import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only: no display is needed or wanted
import matplotlib.pyplot as plt  # noqa: E402

LABELS = {
    "paper": "Off-GLADIUS (paper)",
    "stable": "Off-GLADIUS (stable)",
    "authors": "Off-GLADIUS (authors)",
    "cql": "CQL",
    "optidice": "OptiDICE",
}
# One colour per algorithm, the same in every panel.
COLORS = {
    "paper": "tab:blue",
    "stable": "tab:cyan",
    "authors": "tab:purple",
    "cql": "tab:orange",
    "optidice": "tab:green",
}


def read_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def mean_std(values):
    m = sum(values) / len(values)
    return m, math.sqrt(sum((v - m) ** 2 for v in values) / len(values))


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: plot_curves.py DIR")
    out = sys.argv[1]
    curves = read_rows(os.path.join(out, "curves.csv"))
    results = read_rows(os.path.join(out, "results.csv"))
    if not curves or not results:
        sys.exit(f"{out}: curves.csv or results.csv has no rows")

    envs, algos, lines = [], {}, {}
    for r in results:
        if r["env"] not in envs:
            envs.append(r["env"])
            algos[r["env"]] = []
            lines[r["env"]] = (float(r["dataset_mean_return"]), float(r["solved_threshold"]))
        algos[r["env"]].append(r["algo"])
    # env -> algo -> iteration -> returns over seeds
    series = {}
    for r in curves:
        by_it = series.setdefault(r["env"], {}).setdefault(r["algo"], {})
        by_it.setdefault(int(r["iteration"]), []).append(float(r["eval_return"]))

    fig, axes = plt.subplots(1, len(envs), figsize=(5.2 * len(envs), 4.2), squeeze=False)
    for ax, env in zip(axes[0], envs):
        for algo in algos[env]:
            by_it = series.get(env, {}).get(algo)
            if not by_it:
                continue
            its = sorted(by_it)
            stats = [mean_std(by_it[i]) for i in its]
            mean = [m for m, _ in stats]
            color = COLORS.get(algo)
            ax.plot(its, mean, color=color, label=LABELS.get(algo, algo), linewidth=1.6)
            ax.fill_between(its, [m - s for m, s in stats], [m + s for m, s in stats],
                            color=color, alpha=0.2, linewidth=0)
        dataset_mean, solved = lines[env]
        ax.axhline(dataset_mean, color="dimgray", linestyle="--", linewidth=1.2,
                   label="Dataset Mean Return")
        ax.axhline(solved, color="black", linestyle=":", linewidth=1.4, label="Solved Threshold")
        ax.set_title(env)
        ax.set_xlabel("iteration")
        ax.set_ylabel("evaluation return")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    fig.tight_layout()
    for ext in ("png", "svg"):
        # Written beside, then renamed: a reader never sees half a file.
        final = os.path.join(out, f"curves.{ext}")
        partial = os.path.join(out, f".curves.{ext}.partial")
        fig.savefig(partial, format=ext, dpi=150)
        os.replace(partial, final)
    print(f"wrote {os.path.join(out, 'curves.png')} and {os.path.join(out, 'curves.svg')}")


if __name__ == "__main__":
    main()
