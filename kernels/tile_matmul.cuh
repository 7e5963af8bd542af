// The register-tiled product at the heart of the fused MLP kernels: a batch tile of kRows rows
// (in shared memory) times one chunk of kChunk reduction entries of a layer's weights (staged in
// shared memory by kernels/weight_chunk_pipeline.cuh).
#pragma once

#include <type_traits>

#include "kernels/mlp_shape.hpp"

namespace gladius::kernels {

inline constexpr int kChunk = 32;     // reduction-dimension chunk staged per __syncthreads
inline constexpr int kThreadsX = 32;  // threads over output columns (one warp)
inline constexpr int kThreadsY = 8;   // warps over rows
inline constexpr int kTileThreads = kThreadsX * kThreadsY;
inline constexpr int kColsPerThread = kMaxFusedWidth / kThreadsX;  // 8
// A weight-tile row holds kChunk reduction entries of one output column, padded so that rows
// start 16 bytes apart and a quarter-warp's float4 reads of 8 consecutive rows hit distinct banks.
inline constexpr int kWeightTileStride = kChunk + 4;

// Batch rows per block of the fused MLP kernels: 32 when there are enough rows to fill the
// card, 16 otherwise. Every row is computed the same way in either case (the same products in
// the same order), so the choice never changes a result bit.
template <int kRows>
inline constexpr int kRowsPerThread = kRows / kThreadsY;

template <int kRows>
using TileRows = std::integral_constant<int, kRows>;

// f(TileRows<16>{}) or f(TileRows<32>{}): the launch of a kernel templated on its tile height.
template <class F>
void with_tile_rows(int tile_rows, F&& f) {
  if (tile_rows == 16) {
    f(TileRows<16>{});
  } else {
    f(TileRows<32>{});
  }
}

// f(TileRows<16>{}), then f(TileRows<32>{}): per-kernel setup of every tile height.
template <class F>
void for_each_tile_rows(F&& f) {
  f(TileRows<16>{});
  f(TileRows<32>{});
}

// Activation tiles have a row stride that is a multiple of 4 floats (float4 reads).
__host__ __device__ inline int activation_stride(int max_width) {
  return (max_width + 3) / 4 * 4;
}

// The shared memory of a fused MLP kernel: two activation tiles of kRows rows (a layer reads one
// and writes the other) and then the weight ring (kernels/weight_chunk_pipeline.cuh).
template <int kRows>
struct FusedTileMemory {
  float* act;
  float* act_next;
  float* w_ring;
  int act_stride;

  __device__ FusedTileMemory(float* shared, int max_width)
      : act(shared),
        act_next(shared + kRows * activation_stride(max_width)),
        w_ring(shared + 2 * kRows * activation_stride(max_width)),
        act_stride(activation_stride(max_width)) {}
};

// tile[n][k] = m[n][k] for rows n < valid and columns k < width of the row-major `width`-column
// matrix m, and zero for the other rows of the tile and the columns up to the next multiple of
// 4 (what chunk_matmul requires). Rows past the batch flow through harmlessly and are never
// written out.
template <int kRows>
__device__ void load_padded_tile(float* tile, int tile_stride, const float* __restrict__ m,
                                 int width, int valid) {
  const int padded = activation_stride(width);
  const int tid = threadIdx.y * blockDim.x + threadIdx.x;
  const int threads = blockDim.x * blockDim.y;
  for (int e = tid; e < kRows * padded; e += threads) {
    const int n = e / padded, k = e - n * padded;
    tile[n * tile_stride + k] = n < valid && k < width ? m[n * width + k] : 0.0f;
  }
}

// Shared floats of a weight chunk for up to `width` columns (rounded up to a warp).
__host__ __device__ inline int weight_tile_floats(int width) {
  return ((width + kThreadsX - 1) / kThreadsX) * kThreadsX * kWeightTileStride;
}

// acc[i][j] += sum_{kk < kn} x[n][k0 + kk] * tile[c * kWeightTileStride + kk] for one staged
// chunk (kernels/weight_chunk_pipeline.cuh), with n = ty + kThreadsY i and c = tx + 32 j, in the
// order kk = 0, 1, ..., so that over the chunks of a layer every output sums k = 0 .. depth - 1
// in order. x is the tile in shared memory: row stride x_stride (a multiple of 4), 16-byte
// aligned, and its columns [depth, depth rounded up to 4) must be zero (they meet zero
// weights). A warp reads one float4 of x (broadcast) and 32 float4s of the tile per 4 steps.
// Accumulators of columns >= cols are left unspecified.
template <int kRows>
__device__ __forceinline__ void chunk_matmul(const float* x, int x_stride, int k0, int kn, int cols,
                                             const float* tile,
                                             float (&acc)[kRowsPerThread<kRows>][kColsPerThread]) {
  constexpr int kRpt = kRowsPerThread<kRows>;
  const int tx = threadIdx.x, ty = threadIdx.y;
  const int col_groups = (cols + kThreadsX - 1) / kThreadsX;
  const int kn4 = (kn + 3) / 4 * 4;
  for (int kk = 0; kk < kn4; kk += 4) {
    float4 xv[kRpt];
#pragma unroll
    for (int i = 0; i < kRpt; ++i)
      xv[i] = *reinterpret_cast<const float4*>(x + (ty + kThreadsY * i) * x_stride + k0 + kk);
#pragma unroll
    for (int j = 0; j < kColsPerThread; ++j) {
      if (j < col_groups) {
        const float4 wv =
            *reinterpret_cast<const float4*>(tile + (tx + kThreadsX * j) * kWeightTileStride + kk);
#pragma unroll
        for (int i = 0; i < kRpt; ++i) {
          acc[i][j] = fmaf(xv[i].x, wv.x, acc[i][j]);
          acc[i][j] = fmaf(xv[i].y, wv.y, acc[i][j]);
          acc[i][j] = fmaf(xv[i].z, wv.z, acc[i][j]);
          acc[i][j] = fmaf(xv[i].w, wv.w, acc[i][j]);
        }
      }
    }
  }
}

}  // namespace gladius::kernels
