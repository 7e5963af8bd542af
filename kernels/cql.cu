// Discrete-CQL loss-and-gradient kernel, per row the shared gladius::cql_row so that GPU and
// CPU compute the same function:
//   L = mean_n [ huber(Q(s)[a] - r - g m Q_target(s')[argmax Q(s')]) + alpha cons ],
//   cons = logsumexp Q(s) - Q(s)[a].
//
// One block per replica, as the soft-Bellman kernels: threads stride over the batch rows and a
// CUB block reduction sums the partials in an order fixed by the batch size alone.
#include <cub/block/block_reduce.cuh>

#include "gladius/cql.hpp"
#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"

namespace gladius::kernels {
namespace {

inline constexpr int kCqlThreads = 256;

struct CqlSums {
  float loss;
  float conservative;
  float q_sa;
};

struct SumCql {
  __device__ CqlSums operator()(const CqlSums& x, const CqlSums& y) const {
    return {x.loss + y.loss, x.conservative + y.conservative, x.q_sa + y.q_sa};
  }
};

__global__ void __launch_bounds__(kCqlThreads) cql_loss_kernel(CqlArgs args) {
  using BlockReduce = cub::BlockReduce<CqlSums, kCqlThreads>;
  __shared__ typename BlockReduce::TempStorage temp;

  const int r = blockIdx.x;
  const int batch = args.batch, actions = args.actions;
  const std::size_t block = std::size_t(batch) * actions;
  const float* q_s = args.q + std::size_t(r) * block;
  const float* q_next = args.q_next + std::size_t(r) * block;
  const float* q_target = args.q_target_next + std::size_t(r) * block;
  float* grad = args.grad_q + std::size_t(r) * block;
  const std::int32_t* action = args.action + std::size_t(r) * batch;
  const float* reward = args.reward + std::size_t(r) * batch;
  const float* mask = args.mask + std::size_t(r) * batch;
  const float scale = 1.0f / float(batch);

  CqlSums sum{0.0f, 0.0f, 0.0f};
  for (int n = threadIdx.x; n < batch; n += kCqlThreads) {
    const std::size_t row = std::size_t(n) * actions;
    const CqlRowResult<float> res =
        cql_row(q_s + row, q_next + row, q_target + row, actions, action[n], reward[n], mask[n],
                args.gamma, args.alpha, scale, grad + row);
    sum.loss += res.loss;
    sum.conservative += res.conservative;
    sum.q_sa += res.q_sa;
  }
  const CqlSums total = BlockReduce(temp).Reduce(sum, SumCql{});
  if (threadIdx.x == 0) {
    float* m = args.metrics + std::size_t(r) * kNumMetrics;
    m[kDescentLossSum] += total.loss * scale;
    m[kMeanQSum] += total.q_sa * scale;
    m[kDescentSteps] += 1.0f;
    m[kAscentLossSum] += total.conservative * scale;
    m[kAscentSteps] += 1.0f;
  }
}

}  // namespace

void cql_loss(const CqlArgs& args, cudaStream_t stream) {
  cql_loss_kernel<<<args.replicas, kCqlThreads, 0, stream>>>(args);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
