#!/usr/bin/env bash
# Everything one GPU-machine call should do, within a wall-time budget (the machine's per-call
# limit), in this order:
#   1. the GPU tests (bench/device_run.sh), while the paper runs' datasets are built on the CPU
#      cores (bench/paper_runs.sh PHASE=data: no GPU);
#   2. the paper runs' training (bench/paper_runs.sh PHASE=train), side by side with
#      compute-sanitizer and an Nsight Compute profile of one iteration
#      (bench/device_profile.sh): the sanitizers check correctness only, and of the profile
#      only the per-kernel shapes, occupancy and stall reasons count, not its durations;
#   3. alone on the card, so that their times are clean: the benchmarks and the PyTorch
#      reference (bench/device_run.sh) and the CPU-vs-CUDA training comparison
#      (bench/compare_backends.sh). RESERVE_S seconds of the budget are kept for them.
# The paper runs use the binary just tested, unless its GPU tests failed and a fallback build
# (build-device/fallback: gladius and its libgladius, of an earlier GPU-tested commit) was
# carried. The device call brings back only a few files (8 were seen), so the scripts write into
# a scratch folder and $OUT receives four: logs.tgz (every log), paper.tgz (the paper runs),
# gpu_tests.json and gpu_bench.json. The archives are written on exit, also after a timeout.
#
#   OUT=dir bench/device_full.sh [BUDGET_S=570]
#
# Environment: as bench/device_run.sh, plus RESERVE_S (default 200), PROFILE_TIMEOUT (default
# 90), COMPARE (set to 0: no CPU-vs-CUDA comparison), COMPARE_ITERS (default 400), PROFILE (set
# to 0: no profile), SANITIZE (set to 0: no compute-sanitizer runs), PAPER (set to 0: no paper runs) and NEXT (a second build's folder, as
# bench/device_run.sh's VARIANT, e.g. build-device/next: its GPU tests run after the main
# ones, the profile is of it, and its benchmarks run right after the main build's, in the same
# call on the same card, so that the two compare; its logs are under next/ in logs.tgz).
set -uo pipefail
cd "$(dirname "$0")/.."
final=${OUT:-device-out}
budget=${1:-570}
reserve=${RESERVE_S:-200}
mkdir -p "$final"
FINAL_ABS=$(cd "$final" && pwd)
out=/tmp/gladius-device-logs
rm -rf "$out" && mkdir -p "$out"
OUT_ABS=$out
t0=$(date +%s)
elapsed() { echo $(($(date +%s) - t0)); }
paper=/tmp/gladius-paper
archive() {
  (cd "$paper" 2>/dev/null &&
    tar czf "$FINAL_ABS/paper.tgz" summary.md ./*/*.log ./*/*/metrics.csv 2>/dev/null)
  (cd "$OUT_ABS" && tar czf "$FINAL_ABS/logs.tgz" . 2>/dev/null)
  cp "$OUT_ABS"/gpu_tests.json "$OUT_ABS"/gpu_bench.json "$FINAL_ABS"/ 2>/dev/null
}
trap archive EXIT
trap 'exit 143' TERM INT
export LD_LIBRARY_PATH="$PWD/build-device/libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
summary='^\[  (PASSED|FAILED|SKIPPED) |tests ran|compute-sanitizer|ERROR SUMMARY|RACECHECK SUMMARY|exit'

if [ "${PAPER:-1}" != 0 ]; then
  PHASE=data bash bench/paper_runs.sh build-device/gladius "$paper" >"$out/paper_data.log" 2>&1 &
  data_pid=$!
fi

STAGES=tests OUT=$out bash bench/device_run.sh >"$out/device_tests.log" 2>&1
echo "GPU tests exit $? after $(elapsed) s"
grep -E "$summary" "$out/device_tests.log" | head -20
next=${NEXT:-}
if [ -n "$next" ]; then
  mkdir -p "$out/next"
  VARIANT=$next STAGES=tests OUT=$out/next bash bench/device_run.sh >"$out/next/device_tests.log" 2>&1
  echo "$next GPU tests exit $? after $(elapsed) s"
  grep -E "$summary" "$out/next/device_tests.log" | head -20
fi

if [ "${PAPER:-1}" != 0 ]; then
  wait "$data_pid"
  trainer=build-device/gladius
  if grep -q '^\[  FAILED  \]' "$out/gpu_tests.log" 2>/dev/null && [ -x build-device/fallback/gladius ]; then
    trainer=build-device/fallback/gladius
    echo "GPU tests failed: paper runs use build-device/fallback/gladius"
  fi
  limit=$((budget - $(elapsed) - reserve))
  if [ "$limit" -gt 30 ]; then
    LD_LIBRARY_PATH="$(dirname "$trainer"):$LD_LIBRARY_PATH" \
      PHASE=train bash bench/paper_runs.sh "$trainer" "$paper" cuda "$limit" \
      >"$out/paper_train.log" 2>&1 &
    train_pid=$!
  else
    echo "paper runs: no time left ($limit s)"
  fi
fi

if [ "${SANITIZE:-1}" != 0 ]; then
  VARIANT=$next STAGES=sanitizers OUT=$out bash bench/device_run.sh >"$out/device_sanitizers.log" 2>&1
  echo "sanitizers exit $? after $(elapsed) s"
  grep -E "$summary" "$out/device_sanitizers.log" | head -20
fi

if [ "${PROFILE:-1}" != 0 ]; then
  VARIANT=$next OUT=$out timeout "${PROFILE_TIMEOUT:-90}" bash bench/device_profile.sh >"$out/profile.log" 2>&1
  echo "profile exit $? after $(elapsed) s"
  tail -30 "$out/profile.log"
fi

if [ -n "${train_pid:-}" ]; then
  wait "$train_pid"
  echo "paper runs done after $(elapsed) s"
  tail -14 "$out/paper_train.log"
fi

# With NEXT, the main build's benchmarks first (kept as main_bench.json), then NEXT's with the
# PyTorch reference, into next/.
bench_out=$out
if [ -n "$next" ]; then
  STAGES=bench OUT=$out bash bench/device_run.sh >"$out/device_bench.log" 2>&1
  echo "benchmarks exit $? after $(elapsed) s"
  grep -v '^\[' "$out/device_bench.log" | grep -E 'median|ERROR' | head -40
  cp "$out/gpu_bench.json" "$out/main_bench.json" 2>/dev/null
  bench_out=$out/next
fi
VARIANT=$next STAGES=bench,torch OUT=$bench_out bash bench/device_run.sh >"$bench_out/device_bench.log" 2>&1
echo "benchmarks ${next:+of $next }exit $? after $(elapsed) s"
grep -v '^\[' "$bench_out/device_bench.log" | grep -E 'median|it/s|ERROR|ratio' | head -40

if [ "${COMPARE:-1}" != 0 ]; then
  timeout 90 bash bench/compare_backends.sh build-device/gladius /tmp/gladius-compare \
    "${COMPARE_ITERS:-400}" >"$out/compare.log" 2>&1
  echo "compare_backends exit $? after $(elapsed) s"
  tail -8 "$out/compare.log"
fi

echo "done after $(elapsed) s"
