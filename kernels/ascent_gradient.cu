// One xi step's gradient (docs/DESIGN.md section 1, the ascent) in three launches instead of five:
//
//   ascent_gradient_kernel: per batch tile, the xi forward (forward_layer_chain), then per row
//     the ascent loss e^2, e = m V(s') - xi(s)[a], and its output gradient -2 e / B at the taken
//     action (gladius::ascent_row, the CPU backend's function), then that gradient back down the
//     layers (backward_data_chain), all on chip;
//   mlp_weight_gradients: dW_l = G_l^T a_{l-1} and db_l with mlp_backward's deterministic
//     slice-then-reduce (kernels/mlp_backward.cu), two launches.
//
// The numbers are those of mlp_forward + soft_bellman_ascent + mlp_backward: every row and
// every weight-gradient sum runs the same products in the same order. The loss metric is summed
// in a fixed order that depends on the batch only: 8-row groups in row order, then the groups
// by a fixed warp reduction in the last block of each replica to finish (a block ticket).
#include <algorithm>

#include "gladius/soft_bellman.hpp"
#include "kernels/cuda_check.hpp"
#include "kernels/fused_launch.cuh"
#include "kernels/fused_layer_chain.cuh"
#include "kernels/kernels.hpp"
#include "kernels/tile_matmul.cuh"
#include "kernels/weight_chunk_pipeline.cuh"

namespace gladius::kernels {
namespace {

inline constexpr int kLossGroupRows = 8;  // rows per loss partial sum (the smallest tile)

__host__ __device__ int loss_groups(int rows) {
  return (rows + kLossGroupRows - 1) / kLossGroupRows;
}

// The metric: groups of one replica summed by lane in stride order, then a fixed shuffle tree;
// lane 0's total is the one kept.
__device__ float sum_loss_groups(const float* partial, int groups) {
  float s = 0.0f;
  for (int g = threadIdx.x; g < groups; g += kThreadsX) s += __ldcg(partial + g);
#pragma unroll
  for (int offset = kThreadsX / 2; offset > 0; offset /= 2)
    s += __shfl_down_sync(0xffffffffu, s, offset);
  return s;
}

template <int kRows>
__global__ void __launch_bounds__(kTileThreads)
    ascent_gradient_kernel(MlpShape shape, AscentArgs loss, const float* __restrict__ params,
                           const float* __restrict__ input, std::size_t input_replica_stride,
                           float* hidden, float* __restrict__ xi_out, float* __restrict__ delta,
                           float* __restrict__ loss_partial, unsigned* __restrict__ tickets) {
  static_assert(kRows % kLossGroupRows == 0, "a tile holds whole loss groups");
  constexpr int kGroups = kRows / kLossGroupRows;
  extern __shared__ float4 shared4[];
  __shared__ float row_loss[kRows];
  __shared__ bool finishes;
  FusedTileMemory<kRows> memory(reinterpret_cast<float*>(shared4), shape.max_width);
  const int act_stride = memory.act_stride;
  float* act = memory.act;
  float* act_next = memory.act_next;

  const int rows = loss.batch, actions = loss.actions;
  const TilePlace place = this_block_tile<kRows>(rows);
  const int r = place.replica;
  const float* p = params + r * shape.stride;
  const int last = shape.num_layers - 1;
  const int tid = threadIdx.y * blockDim.x + threadIdx.x;

  {
    WeightChunkPipeline<false> weights(shape, p, 0, last, memory.w_ring, shape.max_width);
    weights.start();
    const int in0 = shape.in[0];
    load_padded_tile<kRows>(act, act_stride,
                            input + r * input_replica_stride + std::size_t(place.row0) * in0, in0,
                            place.valid);
    forward_layer_chain<kRows>(shape, place, p, weights, act, act_next, act_stride, hidden, xi_out);
  }
  __syncthreads();  // the xi tile is complete, and every forward weight chunk has been read

  // The backward's first weight chunks load while the loss rows are computed.
  WeightChunkPipeline<true> weights(shape, p, last, 1, memory.w_ring, shape.max_width);
  if (last >= 1) weights.start();

  // act: xi(s) of the tile's rows. act_next receives G_L = dD/dxi(s), padded like an input tile.
  if (tid < kRows) {
    const int n = tid;
    float* g = act_next + n * act_stride;
    float e2 = 0.0f;
    if (n < place.valid) {
      const std::size_t q_next_stride = loss.q_next_replica_stride != 0
                                            ? loss.q_next_replica_stride
                                            : std::size_t(rows) * actions;
      const int row = place.row0 + n;
      const std::size_t at = std::size_t(r) * rows + row;
      e2 = ascent_row(loss.q_next + r * q_next_stride + std::size_t(row) * actions,
                      act + n * act_stride, actions, loss.action[at], loss.mask[at], loss.lambda[r],
                      1.0f / float(rows), g);
      for (int j = 0; j < actions; ++j) loss.grad_xi[at * actions + j] = g[j];
    } else {
      for (int j = 0; j < actions; ++j) g[j] = 0.0f;
    }
    for (int j = actions; j < activation_stride(actions); ++j) g[j] = 0.0f;
    row_loss[n] = e2;
  }
  {
    float* const consumed = act;
    act = act_next;
    act_next = consumed;
  }
  if (last >= 1) {
    backward_data_chain<kRows>(shape, place, 1, weights, act, act_next, act_stride, hidden, delta,
                               nullptr);
  }

  // The loss metric.
  __syncthreads();  // row_loss is complete
  const int groups = loss_groups(rows);
  float* partial = loss_partial + std::size_t(r) * groups;
  if (tid < kGroups && blockIdx.x * kGroups + tid < groups) {
    float s = 0.0f;
    for (int i = 0; i < kLossGroupRows; ++i) s += row_loss[tid * kLossGroupRows + i];
    partial[blockIdx.x * kGroups + tid] = s;
    __threadfence();  // visible to the block that finishes, before this block takes its ticket
  }
  __syncthreads();
  if (tid == 0) finishes = atomicAdd(tickets + r, 1u) == gridDim.x - 1;
  __syncthreads();
  if (finishes && threadIdx.y == 0) {
    __threadfence();
    const float total = sum_loss_groups(partial, groups);
    if (threadIdx.x == 0) {
      float* m = loss.metrics + std::size_t(r) * kNumMetrics;
      m[kAscentLossSum] += total * (1.0f / float(rows));
      m[kAscentSteps] += 1.0f;
      tickets[r] = 0;  // ready for the next launch
    }
  }
}

}  // namespace

void configure_ascent_gradient() {
  allow_fused_shared_memory(
      [](auto tile) { return ascent_gradient_kernel<decltype(tile)::value>; });
}

std::size_t ascent_gradient_workspace_floats(const MlpShape& shape, int replicas, int rows) {
  return mlp_backward_workspace_floats(shape, replicas, rows) +
         std::size_t(replicas) * loss_groups(rows);
}

void ascent_gradient(const MlpShape& shape, const AscentArgs& loss, const float* params,
                     const float* input, std::size_t input_replica_stride, float* hidden,
                     float* xi_out, float* grad_params, float* workspace, unsigned* tickets,
                     cudaStream_t stream) {
  const int replicas = loss.replicas, rows = loss.batch;
  float* delta = workspace;
  float* weight_partial = workspace + std::size_t(replicas) * rows * shape.hidden_total;
  float* loss_partial = workspace + mlp_backward_workspace_floats(shape, replicas, rows);

  launch_fused_tiles(
      shape, replicas, rows, [&](auto tile, dim3 grid, dim3 block, std::size_t bytes) {
        ascent_gradient_kernel<decltype(tile)::value>
            <<<grid, block, bytes, stream>>>(shape, loss, params, input, input_replica_stride,
                                             hidden, xi_out, delta, loss_partial, tickets);
      });

  mlp_weight_gradients(shape, replicas, rows, input, input_replica_stride, hidden, delta,
                       loss.grad_xi, grad_params, weight_partial, stream);
}

}  // namespace gladius::kernels
