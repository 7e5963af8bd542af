#!/usr/bin/env bash
# One GPU-machine call for the reproduction: the GPU tests (bench/device_run.sh) while the
# datasets are built on the CPU cores, and `gladius reproduce` on the card, within BUDGET_S.
# $OUT receives at most 8 files: the GPU test results, the reproduce log, results.md and
# repro.tgz (every result, curve and log of the run, without datasets, policies and
# checkpoints), written on exit, also after a timeout.
#
#   OUT=dir [ALGOS=paper,stable,...] bench/device_reproduce.sh [BUDGET_S=540] [more reproduce flags]
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-device-out}
budget=${1:-540}
shift || true
mkdir -p "$out"
export LD_LIBRARY_PATH="$PWD/build-device/libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
run=/tmp/gladius-reproduce
archive() {
  cp /tmp/gladius-reproduce.log "$out/reproduce.log" 2>/dev/null
  cp "$run/results.md" "$out/" 2>/dev/null
  (cd "$run" 2>/dev/null && tar czf "$out/repro.tgz" --exclude='*.hdf5' --exclude='*.gppo' \
    --exclude='*.gckpt' . 2>/dev/null)
}
trap archive EXIT
trap 'exit 143' TERM INT
OUT=$out STAGES=tests SANITIZE=0 bash bench/device_run.sh >"$out/tests.log" 2>&1 &
tests=$!
timeout "$budget" build-device/gladius reproduce --out "$run" --force --backend cuda \
  --algos "${ALGOS:-paper,stable,authors,cql,optidice}" "$@" >/tmp/gladius-reproduce.log 2>&1
echo "reproduce exit $?"
wait "$tests"
grep -E '^\[  (PASSED|FAILED) ' "$out/gpu_tests.log" 2>/dev/null | head -20
tail -30 /tmp/gladius-reproduce.log
