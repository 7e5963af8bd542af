#!/usr/bin/env python3
"""The gladius CPU backend beside PyTorch on the CPU, on the same cores, in one run.

Runs the LunarLander paper config (R = 1, batch 1024, 128-128, xi_steps 10, 1M transitions) as
`gladius_cpu_bench --benchmark_filter=BM_LunarLanderIteration` (gladius, every core and one
thread) and `pytorch_reference.py --device cpu` (PyTorch eager, every core and one thread), in
turns, ROUNDS times, in two settings: alone, and with a busy process (an endless loop) pinned to
one of the cores. Each number is the median over the rounds; a PyTorch run stops timing after 60 iterations or
15 s. Prints a markdown section; with
--write it replaces the section between the markers in bench/RESULTS.md.

    .venv/bin/python bench/cpu_vs_pytorch.py --build build [--rounds 3] [--write]

The Python must have torch (e.g. a venv with `pip install torch`).
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
BEGIN, END = "<!-- cpu-vs-pytorch:begin -->", "<!-- cpu-vs-pytorch:end -->"


def gladius_rate(bench, threads):
    """it/s of BM_LunarLanderIteration/threads:<threads> (0: every core)."""
    out = subprocess.run(
        [str(bench), f"--benchmark_filter=BM_LunarLanderIteration/threads:{threads}/",
         "--benchmark_format=json"],
        check=True, capture_output=True, text=True).stdout
    run = json.loads(out)["benchmarks"][0]
    return run["it/s"], run["label"]


def pytorch_rate(threads, iterations):
    out = subprocess.run(
        [sys.executable, str(HERE / "pytorch_reference.py"), "--device", "cpu", "--threads",
         str(threads), "--modes", "eager", "--envs", "LunarLander-v3", "--iterations",
         str(iterations), "--max-seconds", "15"],
        check=True, capture_output=True, text=True).stdout
    result = json.loads(out.splitlines()[0])
    if "error" in result:
        raise RuntimeError("pytorch_reference.py failed: " + result["error"])
    return result["iterations_per_second"], result


def busy_process(cpu):
    """An endless loop pinned to `cpu`: the competing process of the loaded setting."""
    return subprocess.Popen(["taskset", "-c", str(cpu), "sh", "-c", "while :; do :; done"])


def measure(args, cores, loaded):
    hog = busy_process(cores[-1]) if loaded else None
    rows = {}
    labels = {}

    def gladius(threads):
        rate, labels[threads] = gladius_rate(args.bench, threads)
        return rate

    try:
        for _ in range(args.rounds):
            for name, fn in (
                ("gladius, all cores", lambda: gladius(0)),
                ("gladius, 1 thread", lambda: gladius(1)),
                ("PyTorch, all cores", lambda: pytorch_rate(len(cores), args.iterations)[0]),
                ("PyTorch, 1 thread", lambda: pytorch_rate(1, args.iterations)[0]),
            ):
                rows.setdefault(name, []).append(fn())
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
    medians = {name: statistics.median(values) for name, values in rows.items()}
    return medians, rows, labels[0]


def cpu_model():
    for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default="build", help="the CMake build folder")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=60, help="PyTorch timed iterations")
    parser.add_argument("--write", action="store_true", help="update bench/RESULTS.md")
    args = parser.parse_args()
    args.bench = pathlib.Path(args.build) / "bench" / "gladius_cpu_bench"
    if not args.bench.exists():
        sys.exit(f"cpu_vs_pytorch.py: {args.bench} not found; build gladius_cpu_bench first")
    cores = sorted(os.sched_getaffinity(0))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, cwd=HERE).stdout.strip()
    _, torch_info = pytorch_rate(1, 2)
    started = time.strftime("%Y-%m-%d %H:%M")
    alone, alone_all, label = measure(args, cores, loaded=False)
    loaded, loaded_all, _ = measure(args, cores, loaded=True)

    lines = [
        BEGIN,
        f"Measured {started} at commit {commit} by `bench/cpu_vs_pytorch.py` "
        f"({args.rounds} rounds, medians): {len(cores)} cores ({cpu_model()}), "
        f"gladius `{label}`, PyTorch {torch_info['torch']} eager ({torch_info['blas']}). "
        "Config: LunarLander-v3, R = 1, batch 1024, 128-128, xi_steps 10, 1M transitions. "
        f"Loaded: an endless loop pinned to core {cores[-1]}.",
        "",
        "| it/s | alone | loaded | loaded / alone |",
        "|---|---|---|---|",
    ]
    for name in alone:
        lines.append(f"| {name} | {alone[name]:.1f} | {loaded[name]:.1f} | "
                     f"{loaded[name] / alone[name]:.2f} |")
    g, t1, ta = "gladius, all cores", "PyTorch, 1 thread", "PyTorch, all cores"
    lines += [
        "",
        f"gladius on all cores against PyTorch: alone {alone[g] / alone[t1]:.2f}x its "
        f"single thread and {alone[g] / alone[ta]:.2f}x its all-core run; loaded "
        f"{loaded[g] / loaded[t1]:.2f}x and {loaded[g] / loaded[ta]:.2f}x.",
        "",
        "Every round: " + json.dumps({"alone": alone_all, "loaded": loaded_all}),
        END,
    ]
    section = "\n".join(lines)
    print(section)
    if args.write:
        results = HERE / "RESULTS.md"
        text = results.read_text()
        if BEGIN in text and END in text:
            text = text[:text.index(BEGIN)] + section + text[text.index(END) + len(END):]
        else:
            text = text.rstrip("\n") + "\n\n" + section + "\n"
        results.write_text(text)


if __name__ == "__main__":
    main()
