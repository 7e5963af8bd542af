// The register-tiled product at the heart of the fused MLP kernels: a batch tile of kRows rows
// (in shared memory) times one chunk of kChunk reduction entries of a layer's weights (staged in
// shared memory by kernels/weight_chunk_pipeline.cuh).
#pragma once

#include <type_traits>

#include "kernels/mlp_shape.hpp"

namespace gladius::kernels {

inline constexpr int kChunk = 32;     // reduction-dimension chunk staged per __syncthreads
inline constexpr int kThreadsX = 32;  // threadIdx.x: the lanes of a warp
inline constexpr int kThreadsY = 8;   // threadIdx.y: the warps of a block
inline constexpr int kTileThreads = kThreadsX * kThreadsY;
// A warp computes every row of the tile for one slab of a layer's output columns: its lanes are
// kRowLanes (over rows) x kColLanes (over columns), so that per step a warp reads kRowLanes
// distinct activation float4s and kColLanes distinct weight float4s from shared memory (one
// wavefront each) instead of one activation and 32 weight float4s.
inline constexpr int kColLanes = 4;
inline constexpr int kRowLanes = kThreadsX / kColLanes;            // 8
inline constexpr int kColsPerThread = kMaxFusedWidth / kThreadsX;  // 8
// A weight-tile row holds kChunk reduction entries of one output column, padded so that rows
// start 16 bytes apart and the float4 reads of kColLanes consecutive rows hit distinct banks.
inline constexpr int kWeightTileStride = kChunk + 4;

// Batch rows per block of the fused MLP kernels: 8, 16 or 32 (kernels/kernels.hpp
// mlp_tile_rows), the tallest that still gives every multiprocessor of the card blocks to run.
// Every row is computed the same way in each case (the same products in the same order), so the
// choice never changes a result bit.
template <int kRows>
inline constexpr int kRowsPerThread = kRows / kRowLanes;

template <int kRows>
using TileRows = std::integral_constant<int, kRows>;

// f(TileRows<k>{}) for k = tile_rows: the launch of a kernel templated on its tile height.
template <class F>
void with_tile_rows(int tile_rows, F&& f) {
  if (tile_rows == 8) {
    f(TileRows<8>{});
  } else if (tile_rows == 16) {
    f(TileRows<16>{});
  } else {
    f(TileRows<32>{});
  }
}

// f(TileRows<k>{}) for every tile height k: per-kernel setup.
template <class F>
void for_each_tile_rows(F&& f) {
  f(TileRows<8>{});
  f(TileRows<16>{});
  f(TileRows<32>{});
}

// A width rounded up to whole float4s (the columns a padded tile row holds).
__host__ __device__ inline int activation_stride(int max_width) {
  return (max_width + 3) / 4 * 4;
}

// The row stride of the activation tiles of a shape up to max_width wide: whole float4s, and an
// odd number of them, so that the float4s of kRowLanes consecutive rows hit distinct banks.
__host__ __device__ inline int tile_row_stride(int max_width) {
  const int float4s = (max_width + 3) / 4;
  return 4 * (float4s | 1);
}

// Which outputs of a layer `cols` wide a thread accumulates: acc[i][j] is row row(i) and column
// col(j), for i < kRowsPerThread and j < per_lane. Warp w owns the slab of columns
// [w * slab, (w + 1) * slab), slab = kColLanes * per_lane; its lane (r, c) = (lane / kColLanes,
// lane % kColLanes) holds rows r + kRowLanes i and columns w * slab + c + kColLanes j.
struct ThreadOutputs {
  int per_lane;
  int col0;
  int row0;

  __device__ explicit ThreadOutputs(int cols)
      : per_lane((cols + kThreadsX - 1) / kThreadsX),
        col0(int(threadIdx.y) * kColLanes * per_lane + int(threadIdx.x) % kColLanes),
        row0(int(threadIdx.x) / kColLanes) {}

  __device__ int row(int i) const { return row0 + kRowLanes * i; }
  __device__ int col(int j) const { return col0 + kColLanes * j; }
  // Whether this thread's warp has any column below `cols` (the same for the whole warp).
  __device__ bool warp_active(int cols) const {
    return int(threadIdx.y) * kColLanes * per_lane < cols;
  }
};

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
        act_next(shared + kRows * tile_row_stride(max_width)),
        w_ring(shared + 2 * kRows * tile_row_stride(max_width)),
        act_stride(tile_row_stride(max_width)) {}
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
// chunk (kernels/weight_chunk_pipeline.cuh), with n = out.row(i) and c = out.col(j) (out =
// ThreadOutputs(cols)), in the order kk = 0, 1, ..., so that over the chunks of a layer every
// output sums k = 0 .. depth - 1 in order. x is the tile in shared memory: row stride x_stride
// (tile_row_stride), 16-byte aligned, and its columns [depth, depth rounded up to 4) must be zero
// (they meet zero weights). Accumulators of columns >= cols are left unspecified.
template <int kRows>
__device__ __forceinline__ void chunk_matmul(const float* x, int x_stride, int k0, int kn,
                                             const ThreadOutputs& out, const float* tile,
                                             float (&acc)[kRowsPerThread<kRows>][kColsPerThread]) {
  constexpr int kRpt = kRowsPerThread<kRows>;
  const int kn4 = (kn + 3) / 4 * 4;
  const float* x_row = x + out.row(0) * x_stride + k0;
  const float* w_col = tile + out.col(0) * kWeightTileStride;
  for (int kk = 0; kk < kn4; kk += 4) {
    float4 xv[kRpt];
#pragma unroll
    for (int i = 0; i < kRpt; ++i)
      xv[i] = *reinterpret_cast<const float4*>(x_row + kRowLanes * i * x_stride + kk);
#pragma unroll
    for (int j = 0; j < kColsPerThread; ++j) {
      if (j < out.per_lane) {
        const float4 wv =
            *reinterpret_cast<const float4*>(w_col + kColLanes * j * kWeightTileStride + kk);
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
