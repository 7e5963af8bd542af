#!/usr/bin/env bash
# Runs on the GPU machine (from the repository root, build-device/ carried there by
# bench/device_build.sh): GPU tests, compute-sanitizer memcheck and racecheck on the GPU tests,
# then the benchmarks as JSON, all into $OUT (default ./device-out).
#
#   bench/device_run.sh [gtest filter for the sanitizer runs, default $SANITIZER_FILTER or fast
#   cases that cover every kernel]
#
# Environment: STAGES (which of tests,sanitizers,bench,torch to run, comma-separated; default
# all), REPS (benchmark repetitions, default 5), BENCH_FILTER (a benchmark regex),
# BENCH_TIMEOUT / SANITIZER_TIMEOUT / TORCH_TIMEOUT (seconds), TORCH_ARGS (for
# pytorch_reference.py), SKIP_TORCH (set: no PyTorch run), VARIANT (a folder holding another
# build's gladius_gpu_tests, gladius_gpu_bench and libgladius.so.0, e.g. build-device/next: its
# tests and benchmarks run instead, against build-device/libs for everything else).
#
# What the GPU machine needs from the build: build-device/libs, build-device/tests,
# build-device/bench and build-device/gladius (about 40 MiB). bench/compare_backends.sh then
# checks that --backend cpu and --backend cuda train to the same losses.
set -uo pipefail
cd "$(dirname "$0")/.."
build=build-device
out=${OUT:-device-out}
mkdir -p "$out"
export LD_LIBRARY_PATH="$PWD/$build/libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
tests_bin=$build/tests/gladius_gpu_tests
bench_bin=$build/bench/gladius_gpu_bench
if [ -n "${VARIANT:-}" ]; then
  tests_bin=$VARIANT/gladius_gpu_tests
  bench_bin=$VARIANT/gladius_gpu_bench
  export LD_LIBRARY_PATH="$PWD/$VARIANT:$LD_LIBRARY_PATH"
  echo "variant: $VARIANT"
fi
status=0
stages=",${STAGES:-tests,sanitizers,bench,torch},"
stage() { [[ "$stages" == *",$1,"* ]]; }

nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.sm,clocks.max.sm \
  --format=csv | tee "$out/gpu.txt"
git rev-parse HEAD 2>/dev/null | tee "$out/commit.txt" || true

if stage tests; then
  echo "== GPU tests"
  "$tests_bin" --gtest_output="json:$out/gpu_tests.json" 2>&1 |
    tee "$out/gpu_tests.log" | tail -40
  [ "${PIPESTATUS[0]}" -eq 0 ] || status=1
fi

# compute-sanitizer ships with the CUDA toolkit, which the GPU machine may lack.
sanitizer=$(command -v compute-sanitizer || ls -d /usr/local/cuda*/bin/compute-sanitizer 2>/dev/null | head -1 || true)
# Small shapes only: the sanitizers slow kernels down by 10-100x. Every kernel is covered.
filter=${1:-${SANITIZER_FILTER:-'Shapes/CudaAscentGradientTest.*/2:Shapes/CudaAscentGradientTest.*/3:CudaAscentGradient.*:Shapes/CudaMlpTest.ForwardAndBackwardMatchCpu/3:Shapes/CudaMlpTest.ForwardAndBackwardMatchCpu/4:Shapes/CudaMlpTest.ForwardAndBackwardMatchCpu/5:Shapes/CudaMlpTest.ForwardAndBackwardMatchCpu/7:CudaStepKernels.*:CudaBackendTest.BadShapesAreRefused:CudaBaselines.*LossMatchesCpu:CudaBaselines.AddToMatchesCpu'}}
if ! stage sanitizers; then
  :
elif [ -n "$sanitizer" ] && [ -x "$sanitizer" ]; then
  for tool in memcheck racecheck; do
    echo "== compute-sanitizer --tool $tool"
    timeout "${SANITIZER_TIMEOUT:-150}" "$sanitizer" --tool "$tool" --error-exitcode 99 \
      "$tests_bin" \
      --gtest_filter="$filter" >"$out/sanitizer_$tool.log" 2>&1
    rc=$?
    tail -5 "$out/sanitizer_$tool.log"
    [ "$rc" -eq 0 ] || { echo "compute-sanitizer $tool: exit $rc"; status=1; }
  done
else
  echo "compute-sanitizer not found (no CUDA toolkit under /usr/local/cuda*/bin): skipped" |
    tee "$out/sanitizer_skipped.txt"
fi

if stage bench; then
  echo "== benchmarks"
  timeout "${BENCH_TIMEOUT:-240}" "$bench_bin" \
    --benchmark_filter="${BENCH_FILTER:-.}" --benchmark_out="$out/gpu_bench.json" \
    --benchmark_out_format=json --benchmark_repetitions=${REPS:-5} \
    --benchmark_report_aggregates_only=true --benchmark_format=console 2>&1 |
    tee "$out/gpu_bench.log" | grep -E 'median|^Benchmark|ERROR' | head -80
fi

if ! stage torch; then
  :
elif [ -n "${SKIP_TORCH:-}" ]; then
  echo "PyTorch reference skipped (SKIP_TORCH set)"
elif python3 -c 'import torch; assert torch.cuda.is_available()' 2>/dev/null; then
  echo "== PyTorch reference"
  timeout "${TORCH_TIMEOUT:-200}" python3 bench/pytorch_reference.py ${TORCH_ARGS:-} >"$out/pytorch_reference.jsonl" 2>"$out/pytorch_reference.err"
  grep -v '^\[' "$out/pytorch_reference.jsonl" | cut -c1-200
else
  echo "PyTorch with CUDA not available here: reference skipped" | tee "$out/pytorch_skipped.txt"
fi
exit $status
