// What every kernel that applies an Adam step (kernels/adam.cu, and the weight-gradient reduce
// of kernels/mlp_backward.cu when it finishes with Adam) computes alike: the step's scalars from
// the device counters, and the advance of the step counter by the last block to finish.
#pragma once

#include <cstdint>

#include "gladius/adam.hpp"
#include "gladius/backend.hpp"

namespace gladius::kernels {

// t = *step + 1 and, for replica r, the scheduled step size and the two bias corrections.
struct AdamStepScalars {
  std::int64_t t;
  float lr;
  float bias1;
  float bias2;
};

__device__ inline AdamStepScalars adam_step_scalars(const AdamArgs& args, int replica) {
  AdamStepScalars s;
  s.t = *args.step + 1;
  const StepSize step_size = args.step_size[replica];
  s.lr = scheduled_step_size(step_size.c1, step_size.c2, step_size.inverse_time,
                             static_cast<long long>(*args.schedule_clock + 1));
  s.bias1 = adam_bias_correction(args.config.beta1, static_cast<long long>(s.t));
  s.bias2 = adam_bias_correction(args.config.beta2, static_cast<long long>(s.t));
  return s;
}

// Called by every thread of every block of the grid after it has read *args.step (through
// adam_step_scalars): the block that takes the last ticket, when every block has read the
// counter, advances it to t and resets the ticket. So no block of the launch sees the new value.
__device__ inline void finish_adam_step(const AdamArgs& args, std::int64_t t, unsigned* ticket) {
  __syncthreads();  // every thread of the block has read *step
  if (threadIdx.x == 0 && threadIdx.y == 0) {
    __threadfence();
    const unsigned blocks = gridDim.x * gridDim.y * gridDim.z;
    if (atomicAdd(ticket, 1u) == blocks - 1) {
      *args.step = t;
      *ticket = 0;
    }
  }
}

}  // namespace gladius::kernels
