// *counter += 1 on the stream: the device-side step / iteration counters that let a captured
// graph advance Adam's t and the sampler's Philox counter on every replay.
#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"

namespace gladius::kernels {
namespace {

__global__ void increment_kernel(std::int64_t* counter) {
  *counter += 1;
}

}  // namespace

void increment_counter(std::int64_t* counter, cudaStream_t stream) {
  increment_kernel<<<1, 1, 0, stream>>>(counter);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
