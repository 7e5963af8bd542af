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
  constexpr int kRpt = kRowsPerThread<kRows>;
  extern __shared__ float4 shared4[];
  FusedTileMemory<kRows> memory(reinterpret_cast<float*>(shared4), shape.max_width);
  const int act_stride = memory.act_stride;
  float* act = memory.act;            // this layer's input tile
  float* act_next = memory.act_next;  // its output (the next layer's input)

  const int replica = blockIdx.y;
  const int row0 = blockIdx.x * kRows;
  const int valid = min(kRows, rows - row0);
  const int tx = threadIdx.x, ty = threadIdx.y;
  const float* p = params + replica * shape.stride;
  WeightChunkPipeline<false> weights(shape, p, 0, shape.num_layers - 1, memory.w_ring,
                                     shape.max_width);
  weights.start();

  const int in0 = shape.in[0];
  load_padded_tile<kRows>(act, act_stride,
                          input + replica * input_replica_stride + std::size_t(row0) * in0, in0,
                          valid);

  for (int l = 0; l < shape.num_layers; ++l) {
    const int in = shape.in[l], out = shape.out[l], out_padded = activation_stride(out);
    const bool last = l == shape.num_layers - 1;
    float acc[kRpt][kColsPerThread] = {};
    for (int k0 = 0; k0 < in; k0 += kChunk) {
      weights.wait();  // also a barrier: act is written
      chunk_matmul<kRows>(act, act_stride, k0, min(kChunk, in - k0), out, weights.chunk(), acc);
      weights.release();
    }

    float* dst = last ? output + (std::size_t(replica) * rows + row0) * out
                      : hidden + std::size_t(replica) * rows * shape.hidden_total +
                            std::size_t(rows) * shape.hidden_offset[l] + std::size_t(row0) * out;
    const float* bias = p + shape.bias_offset[l];
#pragma unroll
    for (int j = 0; j < kColsPerThread; ++j) {
      const int c = tx + kThreadsX * j;
      if (c >= out_padded) continue;
      const bool real = c < out;
      const float b = real ? bias[c] : 0.0f;
#pragma unroll
      for (int i = 0; i < kRpt; ++i) {
        const int n = ty + kThreadsY * i;
        float v = real ? acc[i][j] + b : 0.0f;
        if (!last) v = fmaxf(v, 0.0f);
        act_next[n * act_stride + c] = v;  // the other buffer: read by no one this layer
        if (real && n < valid) dst[n * out + c] = v;
      }
    }
    float* const consumed = act;
    act = act_next;
    act_next = consumed;
  }
}

}  // namespace

int mlp_tile_rows(int replicas, int rows) {
  return static_cast<long long>(replicas) * ((rows + 31) / 32) >= 2 * multiprocessor_count() ? 32
                                                                                             : 16;
}

std::size_t mlp_shared_bytes(const MlpShape& shape, int tile_rows) {
  return sizeof(float) * (std::size_t(2) * tile_rows * activation_stride(shape.max_width) +
                          weight_ring_floats(shape.max_width));
}

void configure_mlp_forward() {
  MlpShape widest;
  widest.max_width = kMaxFusedWidth;
  for_each_tile_rows([&](auto rows) {
    constexpr int kRows = decltype(rows)::value;
    GLADIUS_CUDA_CHECK(cudaFuncSetAttribute(mlp_forward_kernel<kRows>,
                                            cudaFuncAttributeMaxDynamicSharedMemorySize,
                                            int(mlp_shared_bytes(widest, kRows))));
  });
}

void mlp_forward(const MlpShape& shape, int replicas, int rows, const float* params,
                 const float* input, std::size_t input_replica_stride, float* hidden, float* output,
                 cudaStream_t stream) {
  const int tile_rows = mlp_tile_rows(replicas, rows);
  const dim3 grid((rows + tile_rows - 1) / tile_rows, replicas);
  const dim3 block(kThreadsX, kThreadsY);
  const std::size_t bytes = mlp_shared_bytes(shape, tile_rows);
  with_tile_rows(tile_rows, [&](auto tile) {
    mlp_forward_kernel<decltype(tile)::value><<<grid, block, bytes, stream>>>(
        shape, rows, params, input, input_replica_stride, hidden, output);
  });
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
