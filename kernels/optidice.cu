// OptiDICE loss-and-gradient kernel, per row the shared gladius::optidice_row so that GPU and
// CPU compute the same function (nu loss, w-network regression, weighted behaviour cloning),
// and the element-wise accumulation that sums two backward passes of one network.
//
// One block per replica, as the soft-Bellman kernels: threads stride over the batch rows and a
// CUB block reduction sums the partials in an order fixed by the batch size alone.
#include <cub/block/block_reduce.cuh>

#include "gladius/optidice.hpp"
#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"

namespace gladius::kernels {
namespace {

inline constexpr int kOptiDiceThreads = 256;
inline constexpr int kAddThreads = 256;

struct OptiDiceSums {
  float nu_loss;
  float w_loss;
  float nu_s;
};

struct SumOptiDice {
  __device__ OptiDiceSums operator()(const OptiDiceSums& x, const OptiDiceSums& y) const {
    return {x.nu_loss + y.nu_loss, x.w_loss + y.w_loss, x.nu_s + y.nu_s};
  }
};

__global__ void __launch_bounds__(kOptiDiceThreads) optidice_loss_kernel(OptiDiceArgs args) {
  using BlockReduce = cub::BlockReduce<OptiDiceSums, kOptiDiceThreads>;
  __shared__ typename BlockReduce::TempStorage temp;

  const int r = blockIdx.x;
  const int batch = args.batch, actions = args.actions;
  const std::size_t block = std::size_t(batch) * actions;
  const float* nu = args.nu + std::size_t(r) * 2 * batch;
  const float* nu_init = args.nu_init + std::size_t(r) * batch;
  const float* e = args.e + std::size_t(r) * block;
  const float* logits = args.logits + std::size_t(r) * block;
  float* grad_nu = args.grad_nu + std::size_t(r) * 2 * batch;
  float* grad_nu_init = args.grad_nu_init + std::size_t(r) * batch;
  float* grad_e = args.grad_e + std::size_t(r) * block;
  float* grad_logits = args.grad_logits + std::size_t(r) * block;
  const std::int32_t* action = args.action + std::size_t(r) * batch;
  const float* reward = args.reward + std::size_t(r) * batch;
  const float* mask = args.mask + std::size_t(r) * batch;
  const float scale = 1.0f / float(batch);

  OptiDiceSums sum{0.0f, 0.0f, 0.0f};
  for (int n = threadIdx.x; n < batch; n += kOptiDiceThreads) {
    const std::size_t row = std::size_t(n) * actions;
    const OptiDiceRowResult<float> res =
        optidice_row(nu[n], nu[batch + n], nu_init[n], e + row, logits + row, actions, action[n],
                     reward[n], mask[n], args.gamma, args.alpha, scale, grad_nu + n,
                     grad_nu + batch + n, grad_nu_init + n, grad_e + row, grad_logits + row);
    sum.nu_loss += res.nu_loss;
    sum.w_loss += res.w_loss;
    sum.nu_s += res.nu_s;
  }
  const OptiDiceSums total = BlockReduce(temp).Reduce(sum, SumOptiDice{});
  if (threadIdx.x == 0) {
    float* m = args.metrics + std::size_t(r) * kNumMetrics;
    m[kDescentLossSum] += total.nu_loss * scale;
    m[kMeanQSum] += total.nu_s * scale;
    m[kDescentSteps] += 1.0f;
    m[kAscentLossSum] += total.w_loss * scale;
    m[kAscentSteps] += 1.0f;
  }
}

__global__ void add_kernel(float* dst, const float* src, std::size_t count) {
  const std::size_t stride = std::size_t(gridDim.x) * blockDim.x;
  for (std::size_t i = std::size_t(blockIdx.x) * blockDim.x + threadIdx.x; i < count; i += stride)
    dst[i] += src[i];
}

}  // namespace

void optidice_loss(const OptiDiceArgs& args, cudaStream_t stream) {
  optidice_loss_kernel<<<args.replicas, kOptiDiceThreads, 0, stream>>>(args);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

void add_to(float* dst, const float* src, std::size_t count, cudaStream_t stream) {
  const std::size_t blocks = (count + kAddThreads - 1) / kAddThreads;
  const unsigned grid = static_cast<unsigned>(blocks < 4096 ? blocks : 4096);
  add_kernel<<<grid, kAddThreads, 0, stream>>>(dst, src, count);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
