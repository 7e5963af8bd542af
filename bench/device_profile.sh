#!/usr/bin/env bash
# Nsight Compute profile of one captured Off-GLADIUS iteration's kernels on the GPU machine
# (LunarLander config, R = 1 by default): per kernel its duration, throughput against the
# card's peaks, occupancy, launch shape and warp stall reasons, as text in $OUT/ncu_iteration.txt.
# The benchmark replays the captured graph; ncu profiles each graph node as one launch, so
# skipping the warm-up launches and counting one iteration's nodes (50 for LunarLander) profiles
# one iteration.
#
#   OUT=dir bench/device_profile.sh [BENCH_CASE=2/1] [SKIP=1000] [COUNT=50]
#
# Clocks are left as they are (--clock-control none): the card is shared. NCU_SECTIONS (space-
# separated) picks the report sections; each one costs replays of every kernel. With six
# sections (these four, SchedulerStats and MemoryWorkloadAnalysis) 50 kernels took more than
# 50 s, so give the profile at least 120 s.
set -uo pipefail
cd "$(dirname "$0")/.."
out=${OUT:-device-out}
mkdir -p "$out"
export LD_LIBRARY_PATH="$PWD/build-device/libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
bench_bin=build-device/bench/gladius_gpu_bench
if [ -n "${VARIANT:-}" ]; then  # another build's bench and libgladius (bench/device_run.sh)
  bench_bin=$VARIANT/gladius_gpu_bench
  export LD_LIBRARY_PATH="$PWD/$VARIANT:$LD_LIBRARY_PATH"
fi
ncu=$(command -v ncu || ls -d /usr/local/cuda*/bin/ncu /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1 || true)
if [ -z "$ncu" ] || [ ! -x "$ncu" ]; then
  echo "ncu not found: no profile" | tee "$out/ncu_skipped.txt"
  exit 0
fi
sections=()
for name in ${NCU_SECTIONS:-SpeedOfLight Occupancy LaunchStats WarpStateStats}; do
  sections+=(--section "$name")
done
"$ncu" --clock-control none --launch-skip "${3:-1000}" --launch-count "${4:-50}" "${sections[@]}" \
  "$bench_bin" --benchmark_filter="BM_OffGladiusIteration/${1:-2/1}/" >"$out/ncu_iteration.txt" 2>&1
echo "ncu exit $?"
grep -E '^  [a-z_]+.*\(|Duration|Achieved Occupancy|Issue Slots Busy|Registers Per|Compute \(SM\) Throughput' \
  "$out/ncu_iteration.txt" | head -60
