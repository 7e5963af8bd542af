// Soft-Bellman loss-and-gradient kernels (docs/DESIGN.md section 1), per row the shared
// gladius::descent_row / ascent_row so that GPU and CPU compute the same function.
//
//   descent: L = mean_n [ (r + g m V(s') - Q(s)[a])^2 - g^2 (m V(s') - xi(s)[a])^2 ]
//            (the paper's shape; a replica's DescentShape may weight, Huberise or take the
//            absolute value of the row loss)
//   ascent:  D = mean_n (m V(s') - xi(s)[a])^2
//
// One block of 1024 threads per replica: its threads stride over the batch rows, then a CUB
// block reduction sums the per-thread partials. The order of every sum depends only on the batch
// size, so the metrics are bit-reproducible and independent of the number of replicas.
#include <cub/block/block_reduce.cuh>

#include "gladius/soft_bellman.hpp"
#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"

namespace gladius::kernels {
namespace {

inline constexpr int kLossThreads = 1024;  // one row per thread at the paper's batch

// What the descent reduces over its rows: sums, and the largest |Q(s)[b]|.
struct DescentPartials {
  float loss, q_sa, td, debias, negative, max_abs_q;
};

struct CombineDescentPartials {
  __device__ DescentPartials operator()(const DescentPartials& x, const DescentPartials& y) const {
    return {x.loss + y.loss,     x.q_sa + y.q_sa,         x.td + y.td,
            x.debias + y.debias, x.negative + y.negative, fmaxf(x.max_abs_q, y.max_abs_q)};
  }
};

__global__ void __launch_bounds__(kLossThreads) soft_bellman_descent_kernel(DescentArgs args) {
  using BlockReduce = cub::BlockReduce<DescentPartials, kLossThreads>;
  __shared__ typename BlockReduce::TempStorage temp;

  const int r = blockIdx.x;
  const int batch = args.batch, actions = args.actions;
  const std::size_t block = std::size_t(batch) * actions;
  const float* q_s = args.q + std::size_t(r) * 2 * block;
  const float* q_next = q_s + block;
  float* grad_s = args.grad_q + std::size_t(r) * 2 * block;
  float* grad_next = grad_s + block;
  const float* xi = args.xi + std::size_t(r) * block;
  const std::int32_t* action = args.action + std::size_t(r) * batch;
  const float* reward = args.reward + std::size_t(r) * batch;
  const float* mask = args.mask + std::size_t(r) * batch;
  const float lambda = args.lambda[r];
  const DescentShape shape = args.shape != nullptr ? args.shape[r] : DescentShape{};
  const float scale = 1.0f / float(batch);

  DescentPartials sum{0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  for (int n = threadIdx.x; n < batch; n += kLossThreads) {
    const std::size_t row = std::size_t(n) * actions;
    const int a = action[n];
    const DescentRowResult<float> res =
        descent_row(q_s + row, q_next + row, actions, a, reward[n], mask[n], xi[row + a],
                    args.gamma, lambda, scale, grad_s + row, grad_next + row, shape.debias_weight,
                    shape.huber, shape.abs_residual != 0, shape.debias_cap);
    sum.loss += res.loss;
    sum.q_sa += res.q_sa;
    sum.td += res.td;
    sum.debias += res.debias;
    sum.negative += res.negative;
    for (int j = 0; j < actions; ++j) sum.max_abs_q = fmaxf(sum.max_abs_q, fabsf(q_s[row + j]));
  }
  const DescentPartials total = BlockReduce(temp).Reduce(sum, CombineDescentPartials{});
  if (threadIdx.x == 0) {
    float* m = args.metrics + std::size_t(r) * kNumMetrics;
    m[kDescentLossSum] += total.loss * scale;
    m[kMeanQSum] += total.q_sa * scale;
    m[kDescentSteps] += 1.0f;
    m[kTdTermSum] += total.td * scale;
    m[kDebiasTermSum] += total.debias * scale;
    m[kNegativeRowsSum] += total.negative * scale;
    m[kMaxAbsQ] = fmaxf(m[kMaxAbsQ], total.max_abs_q);
  }
}

__global__ void __launch_bounds__(kLossThreads) soft_bellman_ascent_kernel(AscentArgs args) {
  using BlockReduce = cub::BlockReduce<float, kLossThreads>;
  __shared__ typename BlockReduce::TempStorage temp;

  const int r = blockIdx.x;
  const int batch = args.batch, actions = args.actions;
  const std::size_t block = std::size_t(batch) * actions;
  const std::size_t q_next_stride =
      args.q_next_replica_stride != 0 ? args.q_next_replica_stride : block;
  const float* q_next = args.q_next + std::size_t(r) * q_next_stride;
  const float* xi = args.xi + std::size_t(r) * block;
  float* grad_xi = args.grad_xi + std::size_t(r) * block;
  const std::int32_t* action = args.action + std::size_t(r) * batch;
  const float* mask = args.mask + std::size_t(r) * batch;
  const float lambda = args.lambda[r];
  const float scale = 1.0f / float(batch);

  float sum = 0.0f;
  for (int n = threadIdx.x; n < batch; n += kLossThreads) {
    const std::size_t row = std::size_t(n) * actions;
    sum += ascent_row(q_next + row, xi + row, actions, action[n], mask[n], lambda, scale,
                      grad_xi + row);
  }
  const float total = BlockReduce(temp).Sum(sum);
  if (threadIdx.x == 0) {
    float* m = args.metrics + std::size_t(r) * kNumMetrics;
    m[kAscentLossSum] += total * scale;
    m[kAscentSteps] += 1.0f;
  }
}

}  // namespace

void soft_bellman_descent(const DescentArgs& args, cudaStream_t stream) {
  soft_bellman_descent_kernel<<<args.replicas, kLossThreads, 0, stream>>>(args);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

void soft_bellman_ascent(const AscentArgs& args, cudaStream_t stream) {
  soft_bellman_ascent_kernel<<<args.replicas, kLossThreads, 0, stream>>>(args);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
