#!/usr/bin/env bash
# On one backend (default cuda), what tests/cpu/cli/test_run_lifecycle.cpp checks on the CPU: for
# every algorithm, a run stopped by SIGTERM and a run killed by SIGKILL, each then continued with
# `gladius train --resume`, end with the final checkpoint of an uninterrupted run bit for bit and
# with its metrics rows (wall-time columns aside), evaluations included. Prints one line per case
# and exits non-zero if any differs.
#
#   bench/resume_check.sh GLADIUS_BINARY OUT_DIR [BACKEND=cuda]
set -uo pipefail
here=$(dirname "$(realpath "$0")")
gladius=$(realpath "$1")
out=$(realpath -m "$2")
backend=${3:-cuda}
iters=${ITERS:-10000}
rm -rf "$out" && mkdir -p "$out"
"$gladius" collect --env Acrobot-v1 --behavior heuristic:0.3 --transitions 40000 \
  --random-transitions 10000 --seed 3 --out "$out/data" >"$out/collect.log" 2>&1 ||
  { echo "collect failed: $(tail -3 "$out/collect.log")"; exit 1; }

without_timing() { awk -F, -f "$here/metrics_without_timing.awk" "$1"; }
last_logged() { tail -n 1 "$1/metrics.csv" 2>/dev/null | cut -d, -f1; }

# The training command of ALGO into OUT_DIR, in the array `args`.
train_args() {
  args=(train --algo "$1" --backend "$backend" --dataset "$out/data" --out "$2" \
    --iters "$iters" --log-every 50 --checkpoint-every 1500 --seeds 2 --env Acrobot-v1 \
    --eval-every 2000 --eval-episodes 3)
}

failed=0
for algo in off-gladius cql optidice; do
  train_args "$algo" "$out/$algo-whole"
  "$gladius" "${args[@]}" >"$out/$algo-whole.log" 2>&1 ||
    { echo "$algo: the uninterrupted run failed: $(tail -3 "$out/$algo-whole.log")"; failed=1; continue; }
  for signal in TERM KILL; do
    cut=$out/$algo-$signal
    at=$([ "$signal" = TERM ] && echo $((iters * 3 / 10)) || echo $((iters * 13 / 20)))
    train_args "$algo" "$cut"
    "$gladius" "${args[@]}" >"$cut.log" 2>&1 &
    pid=$!
    while kill -0 "$pid" 2>/dev/null; do
      logged=$(last_logged "$cut")
      [[ "$logged" =~ ^[0-9]+$ ]] && [ "$logged" -ge "$at" ] && break
      sleep 0.02
    done
    kill -"$signal" "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    stopped=$?
    "$gladius" train --resume "$cut" >"$cut.resume.log" 2>&1 ||
      { echo "$algo $signal: the resume failed: $(tail -3 "$cut.resume.log")"; failed=1; continue; }
    from=$(grep -o 'from iteration [0-9]*' "$cut.resume.log" | head -1)
    final=checkpoint-$iters.gckpt
    if cmp -s "$cut/$final" "$out/$algo-whole/$final" &&
      diff -q <(without_timing "$cut/metrics.csv") <(without_timing "$out/$algo-whole/metrics.csv") >/dev/null; then
      echo "$algo $signal (exit $stopped, resumed $from): identical"
    else
      echo "$algo $signal (exit $stopped, resumed $from): DIFFERS from the uninterrupted run"
      failed=1
    fi
  done
done
exit "$failed"
