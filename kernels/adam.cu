// Adam over a network's whole flat parameter buffer (all replicas) in one launch, per element
// the shared gladius::adam_update:
//   t = *step + 1,  bias1 = 1 - b1^t,  bias2 = 1 - b2^t,
//   lr = c1 or c1 / (c2 + *schedule_clock + 1)  (the schedule runs on the iteration clock)
// (the shared scheduled_step_size / adam_bias_correction, so both backends round alike)
//   m <- b1 m + (1-b1) g;  v <- b2 v + (1-b2) g^2;  p <- p - lr_t m/bias1 / (sqrt(v/bias2) + eps)
// with the replica's optional gradient clipping and decoupled weight decay (StepSize).
// Grid (chunks, replicas); each thread updates 4 consecutive floats (16-byte accesses when the
// stride allows). Every block reads *step, then takes a ticket; the block that takes the last
// ticket (every block has read *step by then) advances *step and resets the ticket. So one
// launch does the update and the count, and no block sees the new value.
#include <cstdint>

#include "gladius/adam.hpp"
#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"

namespace gladius::kernels {
namespace {

inline constexpr int kAdamThreads = 256;
inline constexpr int kAdamVector = 4;

// The floats [i0, i0 + 4) of the replica block starting at `base`.
__device__ void update(const AdamArgs& args, std::size_t base, std::size_t i0, float lr,
                       float bias1, float bias2, float clip, float decay) {
  const AdamConfig c = args.config;
  const std::size_t offset = base + i0;
  float* p = args.params + offset;
  float* m = args.m + offset;
  float* v = args.v + offset;
  const float* g = args.grads + offset;
  const auto bits =
      reinterpret_cast<std::uintptr_t>(args.params) | reinterpret_cast<std::uintptr_t>(args.grads) |
      reinterpret_cast<std::uintptr_t>(args.m) | reinterpret_cast<std::uintptr_t>(args.v);
  // 16-byte accesses when every replica block of every array starts 16-byte aligned.
  if (args.stride % kAdamVector == 0 && bits % 16 == 0) {
    float4 pv = *reinterpret_cast<float4*>(p), mv = *reinterpret_cast<float4*>(m);
    float4 vv = *reinterpret_cast<float4*>(v);
    const float4 gv = *reinterpret_cast<const float4*>(g);
    adam_update(pv.x, mv.x, vv.x, gv.x, lr, c.beta1, c.beta2, c.eps, bias1, bias2, clip, decay);
    adam_update(pv.y, mv.y, vv.y, gv.y, lr, c.beta1, c.beta2, c.eps, bias1, bias2, clip, decay);
    adam_update(pv.z, mv.z, vv.z, gv.z, lr, c.beta1, c.beta2, c.eps, bias1, bias2, clip, decay);
    adam_update(pv.w, mv.w, vv.w, gv.w, lr, c.beta1, c.beta2, c.eps, bias1, bias2, clip, decay);
    *reinterpret_cast<float4*>(p) = pv;
    *reinterpret_cast<float4*>(m) = mv;
    *reinterpret_cast<float4*>(v) = vv;
  } else {
    const std::size_t n = min(std::size_t(kAdamVector), args.stride - i0);
    for (std::size_t k = 0; k < n; ++k)
      adam_update(p[k], m[k], v[k], g[k], lr, c.beta1, c.beta2, c.eps, bias1, bias2, clip, decay);
  }
}

__global__ void __launch_bounds__(kAdamThreads) adam_kernel(AdamArgs args, unsigned* ticket) {
  const int r = blockIdx.y;
  const std::int64_t t = *args.step + 1;
  const StepSize step_size = args.step_size[r];
  const float lr = scheduled_step_size(step_size.c1, step_size.c2, step_size.inverse_time,
                                       static_cast<long long>(*args.schedule_clock + 1));
  const AdamConfig c = args.config;
  const float bias1 = adam_bias_correction(c.beta1, static_cast<long long>(t));
  const float bias2 = adam_bias_correction(c.beta2, static_cast<long long>(t));

  const std::size_t base = std::size_t(r) * args.stride;
  const std::size_t i0 = (std::size_t(blockIdx.x) * kAdamThreads + threadIdx.x) * kAdamVector;
  if (i0 < args.stride) {
    update(args, base, i0, lr, bias1, bias2, step_size.grad_clip, step_size.weight_decay);
  }

  __syncthreads();  // every thread of the block has read *step
  if (threadIdx.x == 0) {
    __threadfence();
    const unsigned blocks = gridDim.x * gridDim.y;
    if (atomicAdd(ticket, 1u) == blocks - 1) {
      *args.step = t;
      *ticket = 0;
    }
  }
}

}  // namespace

void adam_step(const AdamArgs& args, unsigned* ticket, cudaStream_t stream) {
  const std::size_t per_block = std::size_t(kAdamThreads) * kAdamVector;
  const dim3 grid(unsigned((args.stride + per_block - 1) / per_block), args.replicas);
  adam_kernel<<<grid, kAdamThreads, 0, stream>>>(args, ticket);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
