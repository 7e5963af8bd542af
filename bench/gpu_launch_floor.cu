// The launch floor on the card (docs/DESIGN.md section 4): an empty kernel back to back, launch +
// synchronise, and CUDA-graph replay per node. Every Off-GLADIUS iteration is a few dozen
// small kernels, so these numbers bound what any per-stage design can reach.
#include <benchmark/benchmark.h>
#include <cuda_runtime_api.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>

namespace {

#define BENCH_CUDA(expr)                                                 \
  do {                                                                   \
    const cudaError_t status_ = (expr);                                  \
    if (status_ != cudaSuccess) {                                        \
      std::fprintf(stderr, "%s:%d: %s: %s\n", __FILE__, __LINE__, #expr, \
                   cudaGetErrorString(status_));                         \
      std::abort();                                                      \
    }                                                                    \
  } while (0)

__global__ void empty_kernel() {}

bool have_device(benchmark::State& state) {
  int count = 0;
  if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
    state.SkipWithError("no CUDA device");
    return false;
  }
  return true;
}

constexpr int kLaunches = 1000;

// Device time per empty kernel when kLaunches are enqueued back to back.
void BM_EmptyKernelBackToBack(benchmark::State& state) {
  if (!have_device(state)) return;
  cudaStream_t stream;
  BENCH_CUDA(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
  cudaEvent_t start, stop;
  BENCH_CUDA(cudaEventCreate(&start));
  BENCH_CUDA(cudaEventCreate(&stop));
  for (int i = 0; i < 100; ++i) empty_kernel<<<1, 1, 0, stream>>>();
  BENCH_CUDA(cudaStreamSynchronize(stream));
  for (auto _ : state) {
    BENCH_CUDA(cudaEventRecord(start, stream));
    for (int i = 0; i < kLaunches; ++i) empty_kernel<<<1, 1, 0, stream>>>();
    BENCH_CUDA(cudaEventRecord(stop, stream));
    BENCH_CUDA(cudaEventSynchronize(stop));
    float ms = 0;
    BENCH_CUDA(cudaEventElapsedTime(&ms, start, stop));
    state.SetIterationTime(ms * 1e-3 / kLaunches);
  }
  BENCH_CUDA(cudaEventDestroy(start));
  BENCH_CUDA(cudaEventDestroy(stop));
  BENCH_CUDA(cudaStreamDestroy(stream));
}
BENCHMARK(BM_EmptyKernelBackToBack)->UseManualTime()->MinTime(0.02)->Unit(benchmark::kMicrosecond);

// Host wall time of one launch followed by cudaStreamSynchronize (the round trip a host
// read inside an iteration would cost).
void BM_LaunchAndSync(benchmark::State& state) {
  if (!have_device(state)) return;
  cudaStream_t stream;
  BENCH_CUDA(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
  for (int i = 0; i < 100; ++i) empty_kernel<<<1, 1, 0, stream>>>();
  BENCH_CUDA(cudaStreamSynchronize(stream));
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    empty_kernel<<<1, 1, 0, stream>>>();
    BENCH_CUDA(cudaStreamSynchronize(stream));
    const auto t1 = std::chrono::steady_clock::now();
    state.SetIterationTime(std::chrono::duration<double>(t1 - t0).count());
  }
  BENCH_CUDA(cudaStreamDestroy(stream));
}
BENCHMARK(BM_LaunchAndSync)->UseManualTime()->MinTime(0.02)->Unit(benchmark::kMicrosecond);

// Device time per node of a graph of `nodes` empty kernels in a chain, replayed.
void BM_GraphReplayPerNode(benchmark::State& state) {
  if (!have_device(state)) return;
  const int nodes = static_cast<int>(state.range(0));
  cudaStream_t stream;
  BENCH_CUDA(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
  cudaGraph_t graph;
  cudaGraphExec_t exec;
  BENCH_CUDA(cudaStreamBeginCapture(stream, cudaStreamCaptureModeThreadLocal));
  for (int i = 0; i < nodes; ++i) empty_kernel<<<1, 1, 0, stream>>>();
  BENCH_CUDA(cudaStreamEndCapture(stream, &graph));
  BENCH_CUDA(cudaGraphInstantiate(&exec, graph, 0));
  cudaEvent_t start, stop;
  BENCH_CUDA(cudaEventCreate(&start));
  BENCH_CUDA(cudaEventCreate(&stop));
  for (int i = 0; i < 10; ++i) BENCH_CUDA(cudaGraphLaunch(exec, stream));
  BENCH_CUDA(cudaStreamSynchronize(stream));
  constexpr int kReplays = 20;
  for (auto _ : state) {
    BENCH_CUDA(cudaEventRecord(start, stream));
    for (int i = 0; i < kReplays; ++i) BENCH_CUDA(cudaGraphLaunch(exec, stream));
    BENCH_CUDA(cudaEventRecord(stop, stream));
    BENCH_CUDA(cudaEventSynchronize(stop));
    float ms = 0;
    BENCH_CUDA(cudaEventElapsedTime(&ms, start, stop));
    state.SetIterationTime(ms * 1e-3 / (double(kReplays) * nodes));
  }
  BENCH_CUDA(cudaEventDestroy(start));
  BENCH_CUDA(cudaEventDestroy(stop));
  BENCH_CUDA(cudaGraphExecDestroy(exec));
  BENCH_CUDA(cudaGraphDestroy(graph));
  BENCH_CUDA(cudaStreamDestroy(stream));
}
BENCHMARK(BM_GraphReplayPerNode)
    ->Arg(1)
    ->Arg(10)
    ->Arg(100)
    ->UseManualTime()
    ->MinTime(0.02)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
