// The register-tiled product at the heart of the fused MLP kernels: a batch tile of
// kTileRows rows (in shared memory) times one layer's weights (staged through shared memory in
// chunks of kChunk along the reduction dimension).
#pragma once

#include "kernels/mlp_shape.hpp"

namespace gladius::kernels {

inline constexpr int kTileRows = 32;  // batch rows per block
inline constexpr int kChunk = 32;     // reduction-dimension chunk staged per __syncthreads
inline constexpr int kThreadsX = 32;  // threads over output columns (one warp)
inline constexpr int kThreadsY = 8;   // warps over rows
inline constexpr int kTileThreads = kThreadsX * kThreadsY;
inline constexpr int kRowsPerThread = kTileRows / kThreadsY;       // 4
inline constexpr int kColsPerThread = kMaxFusedWidth / kThreadsX;  // 8
inline constexpr int kWeightTileStride = kChunk + 1;               // +1: conflict-free column reads

// Shared floats of a weight chunk for up to `width` columns (rounded up to a warp).
__host__ __device__ inline int weight_tile_floats(int width) {
  return ((width + kThreadsX - 1) / kThreadsX) * kThreadsX * kWeightTileStride;
}

// acc[i][j] += sum_{k < depth} x[n][k] * B(c, k), with n = ty + kThreadsY i, c = tx + 32 j:
//   kTransposed = false: B(c, k) = w[c * depth + k]  (W is cols x depth: the forward X W^T)
//   kTransposed = true:  B(c, k) = w[k * cols + c]   (W is depth x cols: the backward G W)
// x is the tile in shared memory (row stride x_stride). Thread (tx, ty) owns rows
// ty + 8 i and columns tx + 32 j: a warp reads one x value (broadcast) and 32 consecutive
// weight-tile entries (stride kChunk + 1 words apart, so distinct banks). Accumulators of
// columns >= cols are left unspecified. Starts with a barrier, so x may have been written by
// other threads just before the call.
template <bool kTransposed>
__device__ __forceinline__ void tile_matmul(const float* x, int x_stride, int depth, int cols,
                                            const float* __restrict__ w, float* w_tile,
                                            float (&acc)[kRowsPerThread][kColsPerThread]) {
  const int tx = threadIdx.x, ty = threadIdx.y;
  const int tid = ty * kThreadsX + tx;
  const int col_groups = (cols + kThreadsX - 1) / kThreadsX;
  for (int k0 = 0; k0 < depth; k0 += kChunk) {
    const int kn = min(kChunk, depth - k0);
    __syncthreads();  // x is written, the previous chunk is consumed
    for (int e = tid; e < cols * kChunk; e += kTileThreads) {
      int c, kk;
      if constexpr (kTransposed) {
        kk = e / cols;  // consecutive threads: consecutive c, coalesced rows of W
        c = e - kk * cols;
      } else {
        c = e / kChunk;  // consecutive threads: consecutive k within a row of W
        kk = e - c * kChunk;
      }
      float value = 0.0f;
      if (kk < kn) value = kTransposed ? w[(k0 + kk) * cols + c] : w[c * depth + k0 + kk];
      w_tile[c * kWeightTileStride + kk] = value;
    }
    __syncthreads();
#pragma unroll 4
    for (int kk = 0; kk < kn; ++kk) {
      float xv[kRowsPerThread];
#pragma unroll
      for (int i = 0; i < kRowsPerThread; ++i) xv[i] = x[(ty + kThreadsY * i) * x_stride + k0 + kk];
#pragma unroll
      for (int j = 0; j < kColsPerThread; ++j) {
        if (j < col_groups) {
          const float wv = w_tile[(tx + kThreadsX * j) * kWeightTileStride + kk];
#pragma unroll
          for (int i = 0; i < kRowsPerThread; ++i) acc[i][j] = fmaf(xv[i], wv, acc[i][j]);
        }
      }
    }
  }
}

}  // namespace gladius::kernels
