// Sample-and-gather: per replica r and batch row n,
//   i = sample_index(seeds[r], *iteration, stream, n, size)   (Philox, gladius/philox.hpp)
//   obs_pair[r][n] = obs[i],  obs_pair[r][B + n] = next_obs[i],  action/reward/mask[r][n] = .[i]
// Grid (row chunks of 256, replicas). Each thread draws one index into shared memory; the
// block then copies the observation rows cooperatively (consecutive threads, consecutive
// floats). *iteration is read on the device, so a graph replay draws a fresh batch.
#include "gladius/philox.hpp"
#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"

namespace gladius::kernels {
namespace {

inline constexpr int kSampleThreads = 256;

__global__ void __launch_bounds__(kSampleThreads)
    sample_transitions_kernel(DatasetView data, SampleArgs args) {
  __shared__ std::uint32_t index[kSampleThreads];
  const int r = blockIdx.y;
  const int row0 = blockIdx.x * kSampleThreads;
  const int rows = min(kSampleThreads, args.batch - row0);
  const std::int64_t iteration = *args.iteration;
  const std::size_t out_row = std::size_t(r) * args.batch + row0;

  if (int(threadIdx.x) < rows) {
    const std::uint32_t n = row0 + threadIdx.x;
    const std::uint32_t i = sample_index(args.seeds[r], iteration, args.stream, n,
                                         static_cast<std::uint32_t>(data.size));
    index[threadIdx.x] = i;
    args.action[out_row + threadIdx.x] = data.action[i];
    args.reward[out_row + threadIdx.x] = data.reward[i];
    args.mask[out_row + threadIdx.x] = data.mask[i];
  }
  __syncthreads();

  const int d = data.obs_dim;
  float* s = args.obs_pair + (std::size_t(r) * 2 * args.batch + row0) * d;
  float* s_next = s + std::size_t(args.batch) * d;
  for (int e = threadIdx.x; e < rows * d; e += kSampleThreads) {
    const int n = e / d, k = e - n * d;
    const std::size_t src = std::size_t(index[n]) * d + k;
    s[e] = data.obs[src];
    s_next[e] = data.next_obs[src];
  }
}

}  // namespace

void sample_transitions(const DatasetView& data, const SampleArgs& args, cudaStream_t stream) {
  const dim3 grid((args.batch + kSampleThreads - 1) / kSampleThreads, args.replicas);
  sample_transitions_kernel<<<grid, kSampleThreads, 0, stream>>>(data, args);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
