// Sample-and-gather: per replica r, relative stream j < S and batch row n,
//   i = sample_index(seeds[r], *iteration, stream + j, n, size)   (Philox, gladius/philox.hpp)
//   obs_pair[r][obs_row(j) + n] = obs[i],  obs_pair[r][next_obs_row(j) + n] = next_obs[i],
//   action/reward/mask[meta_offset(j, r) + n] = .[i]            (gladius/sample_layout.hpp)
// Grid (row chunks of 256, replicas, streams). Each thread draws one index into shared memory; the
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
  const int r = blockIdx.y, j = blockIdx.z;
  const SampleLayout layout = args.layout(data.obs_dim);
  const int row0 = blockIdx.x * kSampleThreads;
  const int rows = min(kSampleThreads, args.batch - row0);
  const std::int64_t iteration = *args.iteration;
  const std::size_t out_row = layout.meta_offset(j, r, args.replicas) + row0;

  if (int(threadIdx.x) < rows) {
    const std::uint32_t n = row0 + threadIdx.x;
    const std::uint32_t i = sample_index(args.seeds[r], iteration, args.stream + j, n,
                                         static_cast<std::uint32_t>(data.size));
    index[threadIdx.x] = i;
    args.action[out_row + threadIdx.x] = data.action[i];
    args.reward[out_row + threadIdx.x] = data.reward[i];
    args.mask[out_row + threadIdx.x] = data.mask[i];
  }
  __syncthreads();

  const int d = data.obs_dim;
  float* const pair = args.obs_pair + std::size_t(r) * layout.replica_floats();
  float* __restrict__ s = pair + (layout.obs_row(j) + row0) * d;
  float* __restrict__ s_next = pair + (layout.next_obs_row(j) + row0) * d;
  const float* __restrict__ obs = data.obs;
  const float* __restrict__ next_obs = data.next_obs;
  // Unrolled so that several rows' loads are in flight at once (they are independent).
#pragma unroll 8
  for (int e = threadIdx.x; e < rows * d; e += kSampleThreads) {
    const int n = e / d, k = e - n * d;
    const std::size_t src = std::size_t(index[n]) * d + k;
    s[e] = obs[src];
    s_next[e] = next_obs[src];
  }
}

}  // namespace

void sample_transitions(const DatasetView& data, const SampleArgs& args, cudaStream_t stream) {
  const dim3 grid((args.batch + kSampleThreads - 1) / kSampleThreads, args.replicas, args.streams);
  sample_transitions_kernel<<<grid, kSampleThreads, 0, stream>>>(data, args);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
