#!/usr/bin/env bash
# What evaluation costs a training run, and what running it beside the training saves
# (docs/DESIGN.md section 13): LunarLander-v3 at R = 5 and R = 135, each trained without
# evaluation, with evaluation in place (--eval-overlap off) and beside the training (on), 10
# episodes per replica at every evaluation point. Prints one line per run (wall seconds and the
# share of it the evaluation added over the run without one) and checks that the metrics of
# `off` and `on` agree once the timing columns are dropped.
#
#   bench/eval_overlap.sh GLADIUS_BINARY OUT_DIR [BACKEND=cuda]
#
# ITERS_5 / ITERS_135 (default 5000 / 1000) and EVERY_5 / EVERY_135 (default 1000 / 500) set the
# iterations and the evaluation period of the two sizes.
set -uo pipefail
here=$(dirname "$(realpath "$0")")
gladius=$(realpath "$1")
out=$(realpath -m "$2")
backend=${3:-cuda}
rm -rf "$out" && mkdir -p "$out"
"$gladius" collect --env LunarLander-v3 --behavior heuristic:0.3 --transitions 70000 \
  --random-transitions 30000 --seed 5 --out "$out/data" >"$out/collect.log" 2>&1 ||
  { echo "collect failed: $(tail -3 "$out/collect.log")"; exit 1; }

without_timing() { awk -F, -f "$here/metrics_without_timing.awk" "$1"; }

failed=0
for replicas in 5 135; do
  iters_var=ITERS_$replicas every_var=EVERY_$replicas
  iters=${!iters_var:-$([ "$replicas" = 5 ] && echo 5000 || echo 1000)}
  every=${!every_var:-$([ "$replicas" = 5 ] && echo 1000 || echo 500)}
  base=()
  for mode in none off on; do
    run=$out/r$replicas-$mode
    args=(train --dataset "$out/data" --out "$run" --backend "$backend" --seeds "$replicas"
      --iters "$iters" --log-every "$every" --checkpoint-every "$iters")
    [ "$mode" = none ] || args+=(--env LunarLander-v3 --eval-every "$every" --eval-episodes 10
      --eval-overlap "$mode")
    start=$(date +%s.%N)
    "$gladius" "${args[@]}" >"$run.log" 2>&1 || { echo "R=$replicas $mode failed: $(tail -3 "$run.log")"; failed=1; continue; }
    wall=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { print b - a }')
    [ "$mode" = none ] && base=$wall
    share=$(awk -v w="$wall" -v b="$base" 'BEGIN { print (w - b) / w * 100 }')
    printf 'R=%s iters=%s eval every %s, evaluation %s: %.2f s wall, evaluation adds %.1f%% of it\n' \
      "$replicas" "$iters" "$every" "$mode" "$wall" "$share"
  done
  if ! diff -q <(without_timing "$out/r$replicas-off/metrics.csv") \
    <(without_timing "$out/r$replicas-on/metrics.csv") >/dev/null; then
    echo "R=$replicas: the metrics of --eval-overlap on DIFFER from off"
    failed=1
  fi
done
exit "$failed"
