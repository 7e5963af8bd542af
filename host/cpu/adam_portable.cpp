// adam_kernels.hpp's scalar version and the instruction-set dispatch.
#include "gladius/adam.hpp"
#include "host/cpu/adam_kernels.hpp"
#include "host/cpu/gemm_kernels.hpp"

namespace gladius::cpu {

void adam_range_portable(const AdamRange& r) {
  for (std::size_t i = 0; i < r.count; ++i) {
    adam_update<float>(r.params[i], r.m[i], r.v[i], r.grads[i], r.lr, r.beta1, r.beta2, r.eps,
                       r.bias1, r.bias2, r.grad_clip, r.weight_decay);
  }
}

void adam_range_vectorised(const AdamRange& r) {
  const std::size_t done = adam_range_avx2(r);
  AdamRange tail = r;
  tail.params += done;
  tail.m += done;
  tail.v += done;
  tail.grads += done;
  tail.count -= done;
  adam_range_portable(tail);
}

AdamFunction best_adam() {
  return cpu_has_avx2_fma() ? &adam_range_vectorised : &adam_range_portable;
}

}  // namespace gladius::cpu
