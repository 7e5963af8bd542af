#!/usr/bin/env python3
"""Compares two Google Benchmark JSON files case by case: the median time of each case in both,
and the ratio (before / after, > 1 means the second is faster).

    bench/bench_diff.py before.json after.json

The files are what bench/device_run.sh writes (gpu_bench.json); with bench/device_full.sh NEXT=...
the main build's is main_bench.json and the second build's next/gpu_bench.json in logs.tgz.
"""
import json
import sys


def medians(path):
    with open(path) as f:
        data = json.load(f)
    out = {}
    for b in data.get("benchmarks", []):
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
            continue
        name = b.get("run_name", b["name"])
        out[name] = (b["real_time"], b.get("time_unit", "ns"))
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: bench_diff.py before.json after.json")
    try:
        before, after = medians(sys.argv[1]), medians(sys.argv[2])
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"bench_diff.py: cannot read a benchmark JSON file: {e}")
    print(f"{'case':60s} {'before':>12s} {'after':>12s} {'ratio':>7s}")
    for name, (t0, unit) in before.items():
        if name not in after:
            print(f"{name:60s} {t0:12.2f} {'-':>12s}  ({unit})")
            continue
        t1, _ = after[name]
        ratio = t0 / t1 if t1 > 0 else float("nan")
        print(f"{name:60s} {t0:12.2f} {t1:12.2f} {ratio:7.2f}  ({unit})")


if __name__ == "__main__":
    main()
