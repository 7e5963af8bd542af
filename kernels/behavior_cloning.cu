// Behaviour-cloning loss-and-gradient kernel, per row the shared gladius::behavior_cloning_row
// so that GPU and CPU compute the same function:
//   L = mean_n [ logsumexp z(s_n) - z(s_n)[a_n] ],   dL/dz(s_n) = (softmax z(s_n) - e_{a_n}) / B.
//
// One block per replica, as the CQL kernel: threads stride over the batch rows and a CUB block
// reduction sums the partials in an order fixed by the batch size alone, so loss_sum gets the
// same bits on every run (no atomics).
#include <cub/block/block_reduce.cuh>

#include "gladius/behavior_cloning.hpp"
#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"

namespace gladius::kernels {
namespace {

inline constexpr int kBehaviorCloningThreads = 256;

__global__ void __launch_bounds__(kBehaviorCloningThreads)
    behavior_cloning_loss_kernel(BehaviorCloningArgs args) {
  using BlockReduce = cub::BlockReduce<float, kBehaviorCloningThreads>;
  __shared__ typename BlockReduce::TempStorage temp;

  const int r = blockIdx.x;
  const int batch = args.batch, actions = args.actions;
  const std::size_t block = std::size_t(batch) * actions;
  const float* logits = args.logits + std::size_t(r) * block;
  float* grad = args.grad_logits + std::size_t(r) * block;
  const std::int32_t* action = args.action + std::size_t(r) * batch;
  const float scale = 1.0f / float(batch);

  float sum = 0.0f;
  for (int n = threadIdx.x; n < batch; n += kBehaviorCloningThreads) {
    const std::size_t row = std::size_t(n) * actions;
    sum += behavior_cloning_row(logits + row, actions, action[n], scale, grad + row);
  }
  const float total = BlockReduce(temp).Sum(sum);
  if (threadIdx.x == 0) args.loss_sum[r] += total * scale;
}

}  // namespace

void behavior_cloning_loss(const BehaviorCloningArgs& args, cudaStream_t stream) {
  behavior_cloning_loss_kernel<<<args.replicas, kBehaviorCloningThreads, 0, stream>>>(args);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
