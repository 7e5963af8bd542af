// Fused MLP forward: every layer of a batch tile in one kernel (tiny-cuda-nn style).
//
//   a_0 = x,  z_l = a_{l-1} W_l^T + b_l,  a_l = relu(z_l) (hidden layers),  y = z_L
//
// Grid (row tiles, replicas): block (t, r) runs rows [kRows t, kRows (t + 1)) of replica r
// through all layers, kRows = mlp_tile_rows(replicas, rows). The tile's activations ping-pong
// between two shared buffers (kRows x max_width floats each) and never leave the chip except as
// the hidden cache backward needs; the weights stream through shared memory in chunks of 32
// inputs, several chunks ahead of the multiply (kernels/weight_chunk_pipeline.cuh).
#include <algorithm>

#include "kernels/cuda_check.hpp"
#include "kernels/fused_launch.cuh"
#include "kernels/fused_layer_chain.cuh"
#include "kernels/kernels.hpp"
#include "kernels/tile_matmul.cuh"
#include "kernels/weight_chunk_pipeline.cuh"

namespace gladius::kernels {
namespace {

template <int kRows>
__global__ void __launch_bounds__(kTileThreads)
    mlp_forward_kernel(MlpShape shape, int rows, const float* __restrict__ params,
                       const float* __restrict__ input, std::size_t input_replica_stride,
                       float* __restrict__ hidden, float* __restrict__ output) {
  extern __shared__ float4 shared4[];
  FusedTileMemory<kRows> memory(reinterpret_cast<float*>(shared4), shape.max_width);
  float* act = memory.act;            // this layer's input tile
  float* act_next = memory.act_next;  // its output (the next layer's input)

  const TilePlace place = this_block_tile<kRows>(rows);
  const float* p = params + place.replica * shape.stride;
  WeightChunkPipeline<false> weights(shape, p, 0, shape.num_layers - 1, memory.w_ring,
                                     shape.max_width);
  weights.start();

  const int in0 = shape.in[0];
  load_padded_tile<kRows>(
      act, memory.act_stride,
      input + place.replica * input_replica_stride + std::size_t(place.row0) * in0, in0,
      place.valid);
  forward_layer_chain<kRows>(shape, place, p, weights, act, act_next, memory.act_stride, hidden,
                             output);
}

}  // namespace

int mlp_tile_rows(int replicas, int rows) {
  const auto blocks = [&](int tile_rows) {
    return static_cast<long long>(replicas) * ((rows + tile_rows - 1) / tile_rows);
  };
  const int sms = multiprocessor_count();
  if (blocks(32) >= 2 * sms) return 32;
  return blocks(16) >= sms ? 16 : 8;
}

std::size_t mlp_shared_bytes(const MlpShape& shape, int tile_rows) {
  return sizeof(float) * (std::size_t(2) * tile_rows * tile_row_stride(shape.max_width) +
                          weight_ring_floats(shape.max_width));
}

void configure_mlp_forward() {
  allow_fused_shared_memory([](auto tile) { return mlp_forward_kernel<decltype(tile)::value>; });
}

void mlp_forward(const MlpShape& shape, int replicas, int rows, const float* params,
                 const float* input, std::size_t input_replica_stride, float* hidden, float* output,
                 cudaStream_t stream) {
  launch_fused_tiles(shape, replicas, rows,
                     [&](auto tile, dim3 grid, dim3 block, std::size_t bytes) {
                       mlp_forward_kernel<decltype(tile)::value><<<grid, block, bytes, stream>>>(
                           shape, rows, params, input, input_replica_stride, hidden, output);
                     });
}

}  // namespace gladius::kernels
