// Fused MLP forward: every layer of a batch tile in one kernel (tiny-cuda-nn style).
//
//   a_0 = x,  z_l = a_{l-1} W_l^T + b_l,  a_l = relu(z_l) (hidden layers),  y = z_L
//
// Grid (row tiles, replicas): block (t, r) runs rows [kTileRows t, kTileRows (t + 1)) of
// replica r through all layers. The tile's activations ping-pong between two shared buffers
// (kTileRows x max_width floats each) and never leave the chip except as the hidden cache backward
// needs; each layer's weights are staged through shared memory in chunks of 32 inputs.
#include <algorithm>

#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"
#include "kernels/tile_matmul.cuh"

namespace gladius::kernels {
namespace {

__global__ void __launch_bounds__(kTileThreads)
    mlp_forward_kernel(MlpShape shape, int rows, const float* __restrict__ params,
                       const float* __restrict__ input, std::size_t input_replica_stride,
                       float* __restrict__ hidden, float* __restrict__ output) {
  extern __shared__ float shared[];
  const int act_stride = shape.max_width;
  float* act = shared;                                // this layer's input tile
  float* act_next = shared + kTileRows * act_stride;  // its output (the next layer's input)
  float* w_tile = shared + 2 * kTileRows * act_stride;

  const int replica = blockIdx.y;
  const int row0 = blockIdx.x * kTileRows;
  const int valid = min(kTileRows, rows - row0);
  const int tx = threadIdx.x, ty = threadIdx.y;
  const int tid = ty * kThreadsX + tx;
  const float* p = params + replica * shape.stride;

  // Rows past the batch are zero: they flow through harmlessly and are never written out.
  const int in0 = shape.in[0];
  const float* x = input + replica * input_replica_stride + std::size_t(row0) * in0;
  for (int e = tid; e < kTileRows * in0; e += kTileThreads) {
    const int n = e / in0;
    act[n * act_stride + (e - n * in0)] = n < valid ? x[e] : 0.0f;
  }

  for (int l = 0; l < shape.num_layers; ++l) {
    const int in = shape.in[l], out = shape.out[l];
    const bool last = l == shape.num_layers - 1;
    float acc[kRowsPerThread][kColsPerThread] = {};
    tile_matmul<false>(act, act_stride, in, out, p + shape.weight_offset[l], w_tile, acc);

    float* dst = last ? output + (std::size_t(replica) * rows + row0) * out
                      : hidden + std::size_t(replica) * rows * shape.hidden_total +
                            std::size_t(rows) * shape.hidden_offset[l] + std::size_t(row0) * out;
    const float* bias = p + shape.bias_offset[l];
#pragma unroll
    for (int j = 0; j < kColsPerThread; ++j) {
      const int c = tx + kThreadsX * j;
      if (c >= out) continue;
      const float b = bias[c];
#pragma unroll
      for (int i = 0; i < kRowsPerThread; ++i) {
        const int n = ty + kThreadsY * i;
        float v = acc[i][j] + b;
        if (!last) v = fmaxf(v, 0.0f);
        act_next[n * act_stride + c] = v;  // the other buffer: read by no one this layer
        if (n < valid) dst[n * out + c] = v;
      }
    }
    float* const consumed = act;
    act = act_next;
    act_next = consumed;
  }
}

}  // namespace

std::size_t mlp_shared_bytes(const MlpShape& shape) {
  return sizeof(float) *
         (std::size_t(2) * kTileRows * shape.max_width + weight_tile_floats(shape.max_width));
}

void configure_mlp_forward() {
  MlpShape widest;
  widest.max_width = kMaxFusedWidth;
  GLADIUS_CUDA_CHECK(cudaFuncSetAttribute(mlp_forward_kernel,
                                          cudaFuncAttributeMaxDynamicSharedMemorySize,
                                          int(mlp_shared_bytes(widest))));
}

void mlp_forward(const MlpShape& shape, int replicas, int rows, const float* params,
                 const float* input, std::size_t input_replica_stride, float* hidden, float* output,
                 cudaStream_t stream) {
  const dim3 grid((rows + kTileRows - 1) / kTileRows, replicas);
  const dim3 block(kThreadsX, kThreadsY);
  mlp_forward_kernel<<<grid, block, mlp_shared_bytes(shape), stream>>>(
      shape, rows, params, input, input_replica_stride, hidden, output);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
