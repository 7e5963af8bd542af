#!/usr/bin/env bash
# Trains the same dataset and seed with --backend cpu and --backend cuda and prints their
# metrics side by side (the check that both backends train to the same losses).
#
#   bench/compare_backends.sh GLADIUS_BINARY WORK_DIR [ITERATIONS]
set -euo pipefail
gladius=$1
work=$2
iters=${3:-1000}
mkdir -p "$work"
"$gladius" ppo --env CartPole-v1 --out "$work/ppo.gppo" --quiet
"$gladius" collect --env CartPole-v1 --behavior "ppo:$work/ppo.gppo" --transitions 70000 \
  --random-transitions 30000 --out "$work/cartpole" --force
for backend in cpu cuda; do
  "$gladius" train --dataset "$work/cartpole" --out "$work/run-$backend" --backend "$backend" \
    --iters "$iters" --log-every $((iters / 4)) --seed 3 --force >"$work/train-$backend.log"
done
python3 - "$work" <<'PY'
import csv, sys
work = sys.argv[1]
rows = {b: list(csv.DictReader(open(f"{work}/run-{b}/metrics.csv"))) for b in ("cpu", "cuda")}
worst = 0.0
print("iteration  descent(cpu)  descent(cuda)  ascent(cpu)  ascent(cuda)  mean_q(cpu)  mean_q(cuda)  it/s(cpu)  it/s(cuda)")
for c, g in zip(rows["cpu"], rows["cuda"]):
    for key in ("descent_loss", "ascent_loss", "mean_q"):
        a, b = float(c[key]), float(g[key])
        worst = max(worst, abs(a - b) / max(abs(a), 1e-6))
    print(f"{c['iteration']:>9}  {float(c['descent_loss']):12.6g}  {float(g['descent_loss']):13.6g}"
          f"  {float(c['ascent_loss']):11.6g}  {float(g['ascent_loss']):12.6g}"
          f"  {float(c['mean_q']):11.6g}  {float(g['mean_q']):12.6g}"
          f"  {float(c['it_per_s']):9.1f}  {float(g['it_per_s']):10.1f}")
print(f"largest relative difference of a logged metric: {worst:.3g}")
PY
