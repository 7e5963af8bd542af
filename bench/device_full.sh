#!/usr/bin/env bash
# Everything one GPU-machine call should do, in the order of its importance, within a wall-time
# budget (the machine's per-call limit): the GPU tests, compute-sanitizer, the benchmarks and
# the PyTorch reference (bench/device_run.sh), an Nsight Compute profile of one iteration
# (bench/device_profile.sh), the CPU-vs-CUDA training comparison (bench/compare_backends.sh),
# then the paper runs (bench/paper_runs.sh) with the time left.
# The paper runs' datasets are built on the CPU cores while the benchmarks run (that does not
# touch the GPU). Results go to $OUT; the paper runs and the small logs also as paper.tgz and
# logs.tgz there, since the device call brings back only so many files.
#
#   OUT=dir bench/device_full.sh [BUDGET_S=570]
#
# Environment: as bench/device_run.sh, plus COMPARE (set to 0: no CPU-vs-CUDA comparison),
# COMPARE_ITERS (default 400), PROFILE (set to 0: no Nsight Compute profile,
# bench/device_profile.sh) and PAPER (set to 0: no paper runs).
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-device-out}
budget=${1:-570}
mkdir -p "$out"
OUT_ABS=$(cd "$out" && pwd)
t0=$(date +%s)
paper=/tmp/gladius-paper
export LD_LIBRARY_PATH="$PWD/build-device/libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

if [ "${PAPER:-1}" != 0 ]; then
  PHASE=data bash bench/paper_runs.sh build-device/gladius "$paper" >"$out/paper_data.log" 2>&1 &
  data_pid=$!
fi

OUT=$out bash bench/device_run.sh >"$out/device_run.log" 2>&1
echo "device_run exit $? after $(($(date +%s) - t0)) s"
grep -E '^\[  (PASSED|FAILED|SKIPPED) |tests ran|compute-sanitizer|ERROR SUMMARY|RACECHECK SUMMARY|exit' \
  "$out/device_run.log" | head -30

if [ "${PROFILE:-1}" != 0 ]; then
  OUT=$out timeout 120 bash bench/device_profile.sh >"$out/profile.log" 2>&1
  echo "profile exit $? after $(($(date +%s) - t0)) s"
  tail -30 "$out/profile.log"
fi

if [ "${COMPARE:-1}" != 0 ]; then
  timeout 90 bash bench/compare_backends.sh build-device/gladius /tmp/gladius-compare \
    "${COMPARE_ITERS:-400}" >"$out/compare.log" 2>&1
  echo "compare_backends exit $? after $(($(date +%s) - t0)) s"
  tail -8 "$out/compare.log"
fi

if [ "${PAPER:-1}" != 0 ]; then
  wait "$data_pid"
  left=$((budget - ($(date +%s) - t0) - 20))
  # The paper runs use the binary just tested, unless its GPU tests failed and a fallback build
  # (build-device/fallback: gladius and its libgladius, from an earlier GPU-tested commit) was
  # carried along.
  trainer=build-device/gladius
  if grep -q '^\[  FAILED  \]' "$out/gpu_tests.log" 2>/dev/null && [ -x build-device/fallback/gladius ]; then
    trainer=build-device/fallback/gladius
    echo "GPU tests failed: paper runs use build-device/fallback/gladius"
  fi
  if [ "$left" -gt 30 ]; then
    LD_LIBRARY_PATH="$(dirname "$trainer"):$LD_LIBRARY_PATH" \
      PHASE=train bash bench/paper_runs.sh "$trainer" "$paper" cuda "$left" \
      >"$out/paper_train.log" 2>&1
    tail -14 "$out/paper_train.log"
    # One archive: the device call brings back only so many files.
    (cd "$paper" && tar czf "$OUT_ABS/paper.tgz" summary.md ./*/*.log ./*/*/metrics.csv 2>/dev/null)
  else
    echo "paper runs: no time left ($left s)"
  fi
fi
# The many small logs as one archive too (PyTorch's JSON lines, the sanitizer logs, ...).
(cd "$OUT_ABS" && tar czf logs.tgz --exclude=logs.tgz --exclude=paper.tgz ./*.log ./*.jsonl ./*.err \
  ./*.txt 2>/dev/null)
echo "done after $(($(date +%s) - t0)) s"
