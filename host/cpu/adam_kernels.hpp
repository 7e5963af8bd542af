// Adam (docs/DESIGN.md §1.7) over a contiguous range of one network's floats. The AVX2 version
// runs the operations of gladius::adam_update in the same order, each correctly rounded (no
// contraction into FMAs; vector sqrt and division round as the scalar ones do), so it gives the
// same bits as the scalar loop, and as the CUDA kernel.
#pragma once

#include <cstddef>

namespace gladius::cpu {

struct AdamRange {
  float* params = nullptr;
  float* m = nullptr;
  float* v = nullptr;
  const float* grads = nullptr;
  std::size_t count = 0;
  float lr = 0, beta1 = 0, beta2 = 0, eps = 0, bias1 = 0, bias2 = 0;
  float grad_clip = 0, weight_decay = 0;
};

using AdamFunction = void (*)(const AdamRange&);

// gladius::adam_update per element.
void adam_range_portable(const AdamRange& range);
// The same with 8-float AVX2 vectors over the first count - count % 8 floats, which it returns;
// only where cpu_has_avx2_fma() (gemm_kernels.hpp).
std::size_t adam_range_avx2(const AdamRange& range);
// adam_range_avx2, then adam_range_portable on the tail.
void adam_range_vectorised(const AdamRange& range);
// adam_range_vectorised where the CPU supports AVX2, else adam_range_portable.
AdamFunction best_adam();

}  // namespace gladius::cpu
