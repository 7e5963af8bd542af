// The two layer chains of the fused MLP kernels, for a batch tile already in shared memory:
// forward_layer_chain runs it through every layer, backward_data_chain carries an output
// gradient back down the layers. Both ping-pong between the two activation tiles of
// FusedTileMemory and stream the weights through a WeightChunkPipeline; a kernel may run one
// after the other on the same tile (kernels/ascent_gradient.cu).
#pragma once

#include <cstddef>

#include "kernels/mlp_shape.hpp"
#include "kernels/tile_matmul.cuh"
#include "kernels/weight_chunk_pipeline.cuh"

namespace gladius::kernels {

// Where a block's tile sits: replica `replica`, rows [row0, row0 + valid) of `rows`.
struct TilePlace {
  int rows;
  int replica;
  int row0;
  int valid;
};

// The tile of this block of a fused kernel's (row tiles, replicas) grid.
template <int kRows>
__device__ inline TilePlace this_block_tile(int rows) {
  const int row0 = int(blockIdx.x) * kRows;
  return TilePlace{rows, int(blockIdx.y), row0, min(kRows, rows - row0)};
}

// act (in): the tile's inputs, padded as load_padded_tile leaves them. Runs
//   z_l = a_{l-1} W_l^T + b_l,  a_l = relu(z_l) (hidden layers),  y = z_L
// writing every hidden a_l to the hidden cache (R x rows x hidden_total, layer l at
// rows * hidden_offset[l]) and y to output (R x rows x out_L). act (out): the tile of y, its
// columns up to the next multiple of 4 zero. `weights` streams layers 0 .. L-1 and has been
// started. Ends without a barrier: synchronise before reading the y tile from other threads.
template <int kRows>
__device__ void forward_layer_chain(const MlpShape& shape, const TilePlace& place, const float* p,
                                    WeightChunkPipeline<false>& weights, float*& act,
                                    float*& act_next, int act_stride, float* __restrict__ hidden,
                                    float* __restrict__ output) {
  constexpr int kRpt = kRowsPerThread<kRows>;
  const std::size_t rows = std::size_t(place.rows);
  for (int l = 0; l < shape.num_layers; ++l) {
    const int in = shape.in[l], out = shape.out[l], out_padded = activation_stride(out);
    const bool last = l == shape.num_layers - 1;
    const ThreadOutputs mine(out);
    const bool active = mine.warp_active(out_padded);
    float acc[kRpt][kColsPerThread] = {};
    for (int k0 = 0; k0 < in; k0 += kChunk) {
      weights.wait();  // also a barrier: act is written
      if (active)
        chunk_matmul<kRows>(act, act_stride, k0, min(kChunk, in - k0), mine, weights.chunk(), acc);
      weights.release();
    }

    float* dst = last ? output + (std::size_t(place.replica) * rows + place.row0) * out
                      : hidden + std::size_t(place.replica) * rows * shape.hidden_total +
                            rows * shape.hidden_offset[l] + std::size_t(place.row0) * out;
    const float* bias = p + shape.bias_offset[l];
#pragma unroll
    for (int j = 0; j < kColsPerThread; ++j) {
      const int c = mine.col(j);
      if (j >= mine.per_lane || c >= out_padded) continue;
      const bool real = c < out;
      const float b = real ? bias[c] : 0.0f;
#pragma unroll
      for (int i = 0; i < kRpt; ++i) {
        const int n = mine.row(i);
        float v = real ? acc[i][j] + b : 0.0f;
        if (!last) v = fmaxf(v, 0.0f);
        act_next[n * act_stride + c] = v;  // the other buffer: read by no one this layer
        if (real && n < place.valid) dst[n * out + c] = v;
      }
    }
    float* const consumed = act;
    act = act_next;
    act_next = consumed;
  }
}

// act (in): the tile of G_L = dOut/dy, padded like an input tile. For l = L .. lowest + 1:
//   G_{l-1} = (G_l W_l) * [a_{l-1} > 0]
// written to delta in the hidden-cache layout, and, when lowest is 0, grad_input = G_1 W_1
// (no ReLU on the input; R x rows x in_0). `weights` streams layers L-1 .. lowest (transposed)
// and has been started; `hidden` is the forward's cache for these rows. It is not __restrict__:
// in a kernel that also ran the forward, these reads must see that kernel's own writes (after a
// barrier), which the read-only data path would not guarantee.
template <int kRows>
__device__ void backward_data_chain(const MlpShape& shape, const TilePlace& place, int lowest,
                                    WeightChunkPipeline<true>& weights, float*& act,
                                    float*& act_next, int act_stride, const float* hidden,
                                    float* __restrict__ delta, float* __restrict__ grad_input) {
  constexpr int kRpt = kRowsPerThread<kRows>;
  const std::size_t rows = std::size_t(place.rows);
  const std::size_t cache_base = std::size_t(place.replica) * rows * shape.hidden_total;
  for (int l = shape.num_layers - 1; l >= lowest; --l) {
    const int in = shape.in[l], out = shape.out[l], in_padded = activation_stride(in);
    const ThreadOutputs mine(in);
    const bool active = mine.warp_active(in_padded);
    float acc[kRpt][kColsPerThread] = {};
    for (int k0 = 0; k0 < out; k0 += kChunk) {
      weights.wait();  // also a barrier: act is written
      if (active)
        chunk_matmul<kRows>(act, act_stride, k0, min(kChunk, out - k0), mine, weights.chunk(), acc);
      weights.release();
    }

    if (l > 0) {
      const std::size_t offset =
          cache_base + rows * shape.hidden_offset[l - 1] + std::size_t(place.row0) * in;
      const float* a = hidden + offset;
      float* dst = delta + offset;
#pragma unroll
      for (int j = 0; j < kColsPerThread; ++j) {
        const int c = mine.col(j);
        if (j >= mine.per_lane || c >= in_padded) continue;
#pragma unroll
        for (int i = 0; i < kRpt; ++i) {
          const int n = mine.row(i);
          float v = 0.0f;
          if (n < place.valid && c < in) {
            v = a[n * in + c] > 0.0f ? acc[i][j] : 0.0f;  // relu'(z) = [a > 0]
            dst[n * in + c] = v;
          }
          act_next[n * act_stride + c] = v;
        }
      }
    } else {
      float* dst = grad_input + (std::size_t(place.replica) * rows + place.row0) * in;
#pragma unroll
      for (int j = 0; j < kColsPerThread; ++j) {
        const int c = mine.col(j);
        if (j >= mine.per_lane || c >= in) continue;
#pragma unroll
        for (int i = 0; i < kRpt; ++i) {
          const int n = mine.row(i);
          if (n < place.valid) dst[n * in + c] = acc[i][j];
        }
      }
    }
    float* const consumed = act;
    act = act_next;
    act_next = consumed;
  }
}

}  // namespace gladius::kernels
