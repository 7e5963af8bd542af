// The current device's multiprocessor count, queried once per device and cached (the query is
// not a stream operation, so it is also safe while a stream is being captured).
#include <array>
#include <atomic>

#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"

namespace gladius::kernels {

int multiprocessor_count() {
  constexpr int kMaxDevices = 64;
  static std::array<std::atomic<int>, kMaxDevices> cached{};
  int device = 0;
  GLADIUS_CUDA_CHECK(cudaGetDevice(&device));
  if (device < 0 || device >= kMaxDevices) device = 0;
  int count = cached[device].load(std::memory_order_relaxed);
  if (count == 0) {
    GLADIUS_CUDA_CHECK(cudaDeviceGetAttribute(&count, cudaDevAttrMultiProcessorCount, device));
    cached[device].store(count, std::memory_order_relaxed);
  }
  return count;
}

}  // namespace gladius::kernels
