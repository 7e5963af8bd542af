#!/usr/bin/env python3
"""Learning curves of `gladius train` run folders: one panel per metric, one colour per setting.

    python3 bench/plot_runs.py RUN [RUN ...] --out FIGURE.png
        [--group-by KEYS] [--label NAME=TEXT ...] [--color NAME=COLOR ...] [--panels METRICS]
        [--yscale METRIC=SCALE ...] [--hline METRIC=VALUE[:TEXT] ...]
        [--drop KEY=VALUE[,KEY=VALUE] ...] [--title TEXT] [--size WxH] [--svg]

Reads RUN/metrics.csv (one row per replica per log interval, docs/DESIGN.md §12.3) of each run
folder, and RUN/run.json where present (only for the default title). The replicas of a folder
whose --group-by columns hold equal values are one setting (a group): each panel draws, per
group, the mean over its replicas (its seeds) as a thick line and every replica as a thin line
of the same colour. With several folders, groups are per folder and values, and the legend names
the folder too (--label names folders and groups readably, --color keeps a setting's colour from
figure to figure). Every panel shares the iteration axis. Empty or non-numeric cells (the
`eval_return` of an interval without evaluation) and non-finite values are skipped, so the
evaluation return is drawn only at the iterations that evaluated; a group's mean at an iteration
is over the replicas that have a value there.

Example (the constant step against the diminishing step, in one figure):

    python3 bench/plot_runs.py runs/stable20k runs/decay20k --group-by lr_decay \\
        --label 'runs/stable20k:0=constant step' --label 'runs/decay20k=decay' \\
        --hline eval_return=-100:solved --hline 'eval_return=-162.9:dataset mean' \\
        --yscale max_abs_q=log --out docs/figures/constant-vs-decay.png

Needs python3 with numpy and matplotlib (`apt-get install python3-matplotlib`). Writes only
FIGURE.png, at 100 dpi in 256 colours (small enough to commit), and FIGURE.svg with --svg, each
first to a partial file that is then renamed, so a failed run leaves no damaged figure behind.
"""

import argparse
import csv
import io
import json
import math
import os
import sys

import numpy as np

import matplotlib

matplotlib.use("Agg")  # files only: no display is needed or wanted
import matplotlib.colors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

PROG = "plot_runs.py"
DEFAULT_PANELS = "eval_return,mean_q,max_abs_q,td_term"
# What each metrics.csv column means (docs/DESIGN.md §12.3), for the panel titles.
TITLES = {
    "eval_return": "evaluation return",
    "eval_std": "evaluation return, std over episodes",
    "mean_q": "mean Q(s, a)",
    "max_abs_q": "largest |Q| of a descent batch",
    "td_term": "TD term (interval mean)",
    "debias_term": "bias-correction term (interval mean)",
    "negative_rows": "share of descent rows with negative loss",
    "descent_loss": "descent loss",
    "ascent_loss": "ascent loss",
    "q_grad_norm": "|grad Q|",
    "xi_grad_norm": "|grad xi|",
}
SCALES = ("linear", "log", "symlog")
HLINE_STYLES = [("black", ":"), ("dimgray", "--"), ("tab:gray", "-.")]
DPI = 100


def fail(message):
    sys.exit(f"{PROG}: {message}")


def number(cell):
    """The cell as a finite float, or None for an empty, non-numeric or non-finite cell."""
    if cell is None:
        return None
    try:
        value = float(cell)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def canonical(cell):
    """A value to compare settings by: 1e-3 and 0.001 are one setting, `auto` is itself."""
    value = number(cell)
    return value if value is not None else cell.strip()


def shown(value):
    return f"{value:g}" if isinstance(value, float) else str(value)


def split_pairs(text, option):
    """'a=1,b=2' -> [('a', '1'), ('b', '2')]."""
    pairs = []
    for part in text.split(","):
        key, sep, value = part.partition("=")
        if not sep or not key.strip() or not value.strip():
            fail(f"{option} {text!r}: expected KEY=VALUE[,KEY=VALUE...], e.g. debias_weight=0")
        pairs.append((key.strip(), value.strip()))
    return pairs


class Run:
    """One run folder: its replicas, each with its group values and per-metric series."""

    def __init__(self, folder, group_by, metrics, drops):
        self.folder = folder
        self.name = os.path.basename(os.path.normpath(folder))
        self.path = os.path.join(folder, "metrics.csv")
        if not os.path.isdir(folder):
            fail(f"{folder}: not a folder (give the --out folder of a `gladius train` run)")
        if not os.path.isfile(self.path):
            hint = (" (this run wrote metrics.jsonl: rerun it with --metrics-format csv)"
                    if os.path.isfile(os.path.join(folder, "metrics.jsonl")) else "")
            fail(f"{self.path}: not found{hint}")
        self.info = self._read_run_json()
        self.replicas = {}  # replica id -> {"seed", "key", "series": {metric: {it: value}}}
        try:
            with open(self.path, newline="") as f:
                self._read(csv.DictReader(f), group_by, metrics, drops)
        except (OSError, UnicodeDecodeError, csv.Error) as e:
            fail(f"{self.path}: not readable as CSV ({e})")
        if not self.replicas:
            fail(f"{self.path}: no rows left to draw" + (" after --drop" if drops else ""))

    def _read(self, reader, group_by, metrics, drops):
        columns = reader.fieldnames or []
        drop_keys = [k for pairs in drops for k, _ in pairs]
        for column in ["iteration", "replica"] + group_by + metrics + drop_keys:
            if column not in columns:
                fail(f"{self.path}: no column {column!r} (its columns: "
                     f"{', '.join(columns) if columns else 'none, the file is empty'})")
        has_seed = "seed" in columns
        for line, row in enumerate(reader, start=2):
            self._add_row(row, line, group_by, metrics, drops, has_seed)

    def _read_run_json(self):
        path = os.path.join(self.folder, "run.json")
        if not os.path.isfile(path):
            return {}
        try:
            with open(path) as f:
                info = json.load(f)
        except (OSError, ValueError) as e:
            fail(f"{path}: not readable as JSON ({e})")
        return info if isinstance(info, dict) else {}

    def _add_row(self, row, line, group_by, metrics, drops, has_seed):
        try:
            iteration = int(float(row["iteration"]))
        except (TypeError, ValueError):
            fail(f"{self.path}:{line}: iteration {row['iteration']!r} is not a number")
        for pairs in drops:
            if all(canonical(row[k] or "") == canonical(v) for k, v in pairs):
                return
        replica = row["replica"]
        key = tuple(canonical(row[k] or "") for k in group_by)
        entry = self.replicas.setdefault(replica, {
            "seed": row["seed"] if has_seed else replica, "key": key, "first": line,
            "series": {m: {} for m in metrics}})
        if entry["key"] != key:
            fail(f"{self.path}:{line}: replica {replica} has {', '.join(group_by)} = "
                 f"{', '.join(map(shown, key))} here but {', '.join(map(shown, entry['key']))} "
                 f"on line {entry['first']}: a replica must be one setting")
        for m in metrics:
            value = number(row[m])
            if value is not None:
                # An iteration given twice (a file appended to by hand) keeps its later value.
                entry["series"][m][iteration] = value


class Group:
    def __init__(self, run, key):
        self.run = run
        self.key = key
        self.replicas = []
        self.label = None
        self.color = None

    def series(self, metric):
        """(per-replica (its, values) lists, the mean's (its, values))."""
        lines = []
        by_it = {}
        for r in self.replicas:
            points = sorted(r["series"][metric].items())
            lines.append((np.array([p[0] for p in points]), np.array([p[1] for p in points])))
            for it, v in points:
                by_it.setdefault(it, []).append(v)
        its = np.array(sorted(by_it))
        mean = np.array([np.mean(by_it[i]) for i in its])
        return lines, (its, mean)


def parse_names(option, items, runs, group_by):
    """--label / --color NAME=TEXT: NAME is a run folder, a group's --group-by values in order
    (VALUES, that group in every folder) or FOLDER:VALUES (that group in that folder)."""
    by_folder, by_values, by_folder_values = {}, {}, {}

    def find_run(name):
        for i, run in enumerate(runs):
            if name in (run.folder, os.path.normpath(run.folder), run.name):
                return i
        return None

    def parse_values(text):
        values = [canonical(v) for v in text.split(",")]
        return tuple(values) if len(values) == len(group_by) else None

    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name or not text:
            fail(f"{option} {item!r}: expected NAME=TEXT, NAME a run folder, a group's "
                 f"--group-by values (e.g. 0.001) or FOLDER:VALUES")
        run = find_run(name)
        if run is not None:
            by_folder[run] = text
            continue
        folder, colon, values = name.rpartition(":")
        run = find_run(folder) if colon else None
        key = parse_values(values if colon else name) if group_by else None
        if colon and run is not None and key is not None:
            by_folder_values[(run, key)] = (text, item)
        elif not colon and key is not None:
            by_values[key] = (text, item)
        elif colon and run is None and find_run(name) is None and key is not None:
            fail(f"{option} {item!r}: {folder!r} is no run folder "
                 f"({', '.join(r.name for r in runs)})")
        else:
            folders = ", ".join(r.name for r in runs)
            fail(f"{option} {item!r}: {name!r} is no run folder ({folders})"
                 + (f" nor {len(group_by)} comma-separated value(s) of {','.join(group_by)}, "
                    f"with or without FOLDER: before them" if group_by else
                    " (without --group-by, NAME names a folder)"))
    return by_folder, by_values, by_folder_values


def pick(names, i, key, default):
    """The text that --label / --color gives group `key` of folder i, else `default`."""
    by_folder, by_values, by_folder_values = names
    if (i, key) in by_folder_values:
        return by_folder_values[(i, key)][0]
    if key in by_values:
        return by_values[key][0]
    return default


def check_used(option, names, groups, runs):
    """A NAME that matches no group is a typo or a dropped group: say so, draw nothing."""
    _, by_values, by_folder_values = names
    keys = {g.key for g in groups}
    pairs = {(runs.index(g.run), g.key) for g in groups}
    for key, (_, item) in by_values.items():
        if key not in keys:
            fail(f"{option} {item!r}: no group has these values (groups: "
                 f"{'; '.join(sorted({','.join(map(shown, k)) for k in keys}))})")
    for pair, (_, item) in by_folder_values.items():
        if pair not in pairs:
            fail(f"{option} {item!r}: {runs[pair[0]].name} has no group with these values")


def make_groups(runs, group_by, labels, colors):
    groups = []
    for i, run in enumerate(runs):
        by_key = {}
        for r in run.replicas.values():
            if r["key"] not in by_key:
                by_key[r["key"]] = Group(run, r["key"])
                groups.append(by_key[r["key"]])
            by_key[r["key"]].replicas.append(r)
        for key, g in by_key.items():
            by_folder, by_values, by_folder_values = labels
            if (i, key) in by_folder_values:  # FOLDER:VALUES names the whole entry
                text = by_folder_values[(i, key)][0]
            else:
                setting = by_values[key][0] if key in by_values else ", ".join(
                    f"{k}={shown(v)}" for k, v in zip(group_by, key))
                parts = [by_folder.get(i, run.name)] if (
                    len(runs) > 1 or not group_by or i in by_folder) else []
                text = ", ".join(parts + ([setting] if group_by else []))
            n = len(g.replicas)
            seeds = {r["seed"] for r in g.replicas}
            count = f"{n} seed{'s' if n != 1 else ''}" if len(seeds) == n else f"{n} replicas"
            g.label = f"{text} ({count})"
    check_used("--label", labels, groups, runs)
    check_used("--color", colors, groups, runs)
    palette = plt.get_cmap("tab10" if len(groups) <= 10 else "tab20")
    for n, g in enumerate(groups):
        i = runs.index(g.run)
        g.color = pick(colors, i, g.key, colors[0].get(i, palette(n % palette.N)))
    return groups


def parse_scales(items, panels):
    scales = {}
    for item in items:
        metric, sep, spec = item.partition("=")
        scale, _, threshold = spec.partition(":")
        if not sep or scale not in SCALES:
            fail(f"--yscale {item!r}: expected METRIC=SCALE, SCALE one of {', '.join(SCALES)} "
                 f"(symlog:T makes [-T, T] linear)")
        if metric not in panels:
            fail(f"--yscale {item!r}: {metric!r} is not one of the panels ({','.join(panels)})")
        linthresh = 1.0
        if threshold:
            linthresh = number(threshold)
            if scale != "symlog" or linthresh is None or linthresh <= 0:
                fail(f"--yscale {item!r}: only symlog takes :T, a positive number")
        scales[metric] = (scale, linthresh)
    return scales


def parse_hlines(items, panels):
    hlines = []
    for item in items:
        metric, sep, rest = item.partition("=")
        value_text, _, text = rest.partition(":")
        value = number(value_text)
        if not sep or value is None:
            fail(f"--hline {item!r}: expected METRIC=VALUE[:TEXT], e.g. eval_return=-100:solved")
        if metric not in panels:
            fail(f"--hline {item!r}: {metric!r} is not one of the panels ({','.join(panels)})")
        hlines.append((metric, value, text or f"{metric} = {value:g}"))
    return hlines


def parse_size(text):
    w, sep, h = text.lower().partition("x")
    w, h = number(w), number(h)
    if not sep or w is None or h is None or not (0 < w <= 9 and 0 < h <= 9):
        fail(f"--size {text!r}: expected WxH in inches, each in (0, 9], e.g. 9x6")
    return w, h


def default_title(runs):
    titles = set()
    for run in runs:
        info = run.info
        if not info:
            return None
        env = info.get("env_id") or info.get("run", {}).get("env") or "?"
        preset = info.get("preset")
        titles.add(f"{env}: {info.get('algo', 'gladius train')}"
                   + (f", preset {preset}" if preset else ""))
    return titles.pop() if len(titles) == 1 else None


def draw(args, runs, groups, panels, scales, hlines):
    n = len(panels)
    rows, cols = (n, 1) if n <= 3 else ((n + 1) // 2, 2)
    fig, axes = plt.subplots(rows, cols, sharex=True, squeeze=False, figsize=args.size)
    flat = list(axes.flat)
    spare = None
    if len(flat) > n:  # an odd count in two columns: the legend takes the empty cell, and
        spare = flat[-1]  # the panel above it shows the iteration axis
        spare.axis("off")
        flat[-1 - cols].xaxis.set_tick_params(labelbottom=True)
        flat[-1 - cols].set_xlabel("iteration")
    legend = [Line2D([], [], color=g.color, linewidth=1.8, label=g.label) for g in groups]
    seen_hlines = set()
    for ax, metric in zip(flat, panels):
        scale, linthresh = scales.get(metric, ("linear", 1.0))
        drawn = 0
        for g in groups:
            lines, (its, mean) = g.series(metric)
            for x, y in lines:
                if scale == "log":
                    x, y = x[y > 0], y[y > 0]
                if len(x):
                    ax.plot(x, y, color=g.color, linewidth=0.7, alpha=0.35)
            if scale == "log":
                its, mean = its[mean > 0], mean[mean > 0]
            if len(its):
                drawn += 1
                ax.plot(its, mean, color=g.color, linewidth=1.8,
                        marker="o" if len(its) <= 40 else None, markersize=3)
        for i, (m, value, text) in enumerate(hlines):
            if m != metric:
                continue
            color, style = HLINE_STYLES[i % len(HLINE_STYLES)]
            ax.axhline(value, color=color, linestyle=style, linewidth=1.2)
            if text not in seen_hlines:
                seen_hlines.add(text)
                legend.append(Line2D([], [], color=color, linestyle=style, linewidth=1.2,
                                     label=text))
        if scale == "symlog":
            ax.set_yscale("symlog", linthresh=linthresh)
        elif scale == "log":
            ax.set_yscale("log")
        if drawn == 0:
            print(f"{PROG}: warning: no numeric {metric} in any run", file=sys.stderr)
            ax.text(0.5, 0.5, "no values", transform=ax.transAxes, ha="center", va="center",
                    color="gray")
        title = TITLES.get(metric, metric)
        if metric.startswith("greedy_a") and metric[8:].isdigit():
            title = f"share of probe states where action {metric[8:]} is greedy"
        ax.set_title(f"{title} [{metric}]" + (f", {scale} scale" if scale != "linear" else ""),
                     fontsize="medium")
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize="small")
    for ax in axes[-1]:
        if ax is not spare:
            ax.set_xlabel("iteration")

    title = args.title if args.title is not None else default_title(runs)
    if title:
        fig.suptitle(title, fontsize="large")
    if spare is not None:
        spare.legend(handles=legend, loc="center", fontsize="small", frameon=False)
        fig.tight_layout()  # tight_layout leaves room for the suptitle
        return fig
    ncol = 1 if len(legend) <= 2 else 2 if len(legend) <= 6 else 3
    legend_rows = math.ceil(len(legend) / ncol)
    fig.legend(handles=legend, loc="lower center", ncol=ncol, fontsize="small", frameon=False)
    bottom = min(0.45, (0.19 * legend_rows + 0.08) / args.size[1])  # the legend's inches
    fig.tight_layout(rect=[0, bottom, 1, 1])
    return fig


def save_png(fig, path):
    """A 256-colour PNG: a third of the size of the full-colour one, and the same to the eye
    for lines on white. Pillow comes with matplotlib (it writes matplotlib's own PNGs)."""
    from PIL import Image

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    buffer.seek(0)
    with Image.open(buffer) as image:
        image.convert("RGB").quantize(256).save(path, format="PNG", optimize=True)


def save(fig, out, svg):
    targets = [(out, "png")] + ([(os.path.splitext(out)[0] + ".svg", "svg")] if svg else [])
    for path, fmt in targets:
        partial = os.path.join(os.path.dirname(path) or ".",
                               f".{os.path.basename(path)}.partial")
        try:
            # No date in the SVG (the PNG has none): the same runs draw the same bytes.
            if fmt == "png":
                save_png(fig, partial)
            else:
                fig.savefig(partial, format=fmt, dpi=DPI, metadata={"Date": None})
            os.replace(partial, path)
        except OSError as e:
            if os.path.exists(partial):
                os.remove(partial)
            fail(f"{path}: cannot write ({e})")
        print(f"wrote {path} ({os.path.getsize(path) // 1024} KiB)")


def main():
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Draws the learning curves of one or more `gladius train` run folders "
                    "(their metrics.csv) into one PNG: a panel per metric over the iteration, "
                    "per setting the mean over its seeds (thick) and each seed (thin).",
        epilog="Several folders: groups are per folder and --group-by values, and the legend "
               "names the folder (its --label, else its name). Empty cells (eval_return between "
               "evaluations) are skipped.",
    )
    parser.add_argument("runs", nargs="+", metavar="RUN",
                        help="a folder written by `gladius train --out RUN` (holds metrics.csv)")
    parser.add_argument("--out", required=True, metavar="FILE.png",
                        help="the figure to write; its folder must exist")
    parser.add_argument("--group-by", default="", metavar="KEYS",
                        help="comma-separated metrics.csv columns that make a setting, e.g. "
                             "lr_decay or debias_weight,lr_xi: the replicas of a folder with "
                             "equal values are one group (default: each folder is one group)")
    parser.add_argument("--label", action="append", default=[], metavar="NAME=TEXT",
                        help="legend text for a folder (NAME its path or name), for a setting "
                             "in every folder (NAME its --group-by values in order, e.g. 0.001 "
                             "or 1,0.003; the folder's name stays in front where shown) or the "
                             "whole entry of one folder's group (NAME FOLDER:VALUES); repeatable")
    parser.add_argument("--color", action="append", default=[], metavar="NAME=COLOR",
                        help="a group's or folder's colour (NAME as for --label; COLOR a "
                             "matplotlib colour such as tab:green), to keep one setting's colour "
                             "across figures; repeatable")
    parser.add_argument("--panels", default=DEFAULT_PANELS, metavar="METRICS",
                        help=f"comma-separated metrics.csv columns, one panel each "
                             f"(default: {DEFAULT_PANELS})")
    parser.add_argument("--yscale", action="append", default=[], metavar="METRIC=SCALE",
                        help="a panel's y scale: linear, log (values <= 0 are not drawn) or "
                             "symlog[:T] (linear within [-T, T], default T 1); repeatable")
    parser.add_argument("--hline", action="append", default=[], metavar="METRIC=VALUE[:TEXT]",
                        help="a horizontal reference line in METRIC's panel, named TEXT in the "
                             "legend, e.g. eval_return=-100:solved; repeatable")
    parser.add_argument("--drop", action="append", default=[], metavar="KEY=VALUE[,KEY=VALUE]",
                        help="leave out the replicas whose columns hold all these values, e.g. "
                             "debias_weight=0,lr_xi=3e-3; repeatable")
    parser.add_argument("--title", default=None,
                        help="the figure's title (default: env, algorithm and preset from "
                             "run.json when every folder agrees; '' for none)")
    parser.add_argument("--size", default="9x6", metavar="WxH",
                        help="figure size in inches, each at most 9 (default 9x6, drawn at "
                             f"{DPI} dpi)")
    parser.add_argument("--svg", action="store_true",
                        help="also write FILE.svg beside FILE.png")
    args = parser.parse_args()

    if not args.out.lower().endswith(".png"):
        fail(f"--out {args.out!r}: must name a .png file")
    out_dir = os.path.dirname(os.path.abspath(args.out))
    if not os.path.isdir(out_dir):
        fail(f"--out {args.out!r}: folder {out_dir} does not exist")
    args.size = parse_size(args.size)
    group_by = [k.strip() for k in args.group_by.split(",") if k.strip()]
    panels = [p.strip() for p in args.panels.split(",") if p.strip()]
    if not panels:
        fail("--panels: name at least one metrics.csv column")
    if len(set(panels)) != len(panels):
        fail(f"--panels {args.panels!r}: a column is named twice")
    scales = parse_scales(args.yscale, panels)
    hlines = parse_hlines(args.hline, panels)
    drops = [split_pairs(d, "--drop") for d in args.drop]

    runs = [Run(folder, group_by, panels, drops) for folder in args.runs]
    names = [os.path.normpath(r.folder) for r in runs]
    if len(set(names)) != len(names):
        fail("a run folder is given twice")
    labels = parse_names("--label", args.label, runs, group_by)
    colors = parse_names("--color", args.color, runs, group_by)
    for text, item in ([(c, c) for c in colors[0].values()] + list(colors[1].values())
                       + list(colors[2].values())):
        if not matplotlib.colors.is_color_like(text):
            fail(f"--color {item!r}: {text!r} is no matplotlib colour (e.g. tab:green, #1f77b4)")
    groups = make_groups(runs, group_by, labels, colors)
    fig = draw(args, runs, groups, panels, scales, hlines)
    save(fig, args.out, args.svg)


if __name__ == "__main__":
    main()
