// Fused MLP backward with a deterministic reduction over the batch.
//
// With G_L = dOut/dy (grad_output) and a_0 = x, for l = L .. 1:
//   dW_l = G_l^T a_{l-1},   db_l = sum_n G_l[n],   G_{l-1} = (G_l W_l) * [a_{l-1} > 0]
// and grad_input = G_1 W_1 (no ReLU on the input).
//
// Three launches:
//   1. mlp_backward_data_kernel: the chain G_L -> G_1 (and grad_input) of a kTileRows tile in one
//      kernel, the same shared-memory ping-pong as the forward; writes G_l of every hidden
//      layer to the workspace in the hidden-cache layout.
//   2. weight_grad_partial_kernel: per (64 x 64 tile of dW_l, slice of kSliceRows rows, replica) a
//      register-tiled G^T a over the slice in a fixed order; tiles at input column 0 also sum
//      db. Partial sums go to the workspace, one parameter block per (replica, slice).
//   3. weight_grad_reduce_kernel: grad = sum over slices in slice order; padding floats = 0.
// No atomics: every sum has one fixed order, and the slicing depends on `rows` only, so a
// replica's gradient has the same bits whatever the number of replicas beside it.
#include <algorithm>

#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"
#include "kernels/tile_matmul.cuh"

namespace gladius::kernels {
namespace {

inline constexpr int kGradTile = 64;     // dW tile edge (outputs x inputs)
inline constexpr int kGradChunk = 32;    // rows staged per __syncthreads
inline constexpr int kSliceRows = 256;   // rows per partial sum
inline constexpr int kGradThreads = 16;  // per block edge: 16 x 16 threads, 4 x 4 outputs each
inline constexpr int kGradPerThread = kGradTile / kGradThreads;

int slices_for(int rows) {
  return (rows + kSliceRows - 1) / kSliceRows;
}

__global__ void __launch_bounds__(kTileThreads)
    mlp_backward_data_kernel(MlpShape shape, int rows, const float* __restrict__ params,
                             const float* __restrict__ hidden,
                             const float* __restrict__ grad_output, float* __restrict__ delta,
                             float* __restrict__ grad_input) {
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
  const std::size_t cache_base = std::size_t(replica) * rows * shape.hidden_total;

  const int last = shape.num_layers - 1;
  const int out_last = shape.out[last];
  const float* g = grad_output + (std::size_t(replica) * rows + row0) * out_last;
  for (int e = tid; e < kTileRows * out_last; e += kTileThreads) {
    const int n = e / out_last;
    act[n * act_stride + (e - n * out_last)] = n < valid ? g[e] : 0.0f;
  }

  const int lowest = grad_input != nullptr ? 0 : 1;
  for (int l = last; l >= lowest; --l) {
    const int in = shape.in[l], out = shape.out[l];
    float acc[kRowsPerThread][kColsPerThread] = {};
    tile_matmul<true>(act, act_stride, out, in, p + shape.weight_offset[l], w_tile, acc);

    if (l > 0) {
      const std::size_t offset =
          cache_base + std::size_t(rows) * shape.hidden_offset[l - 1] + std::size_t(row0) * in;
      const float* a = hidden + offset;
      float* dst = delta + offset;
#pragma unroll
      for (int j = 0; j < kColsPerThread; ++j) {
        const int c = tx + kThreadsX * j;
        if (c >= in) continue;
#pragma unroll
        for (int i = 0; i < kRowsPerThread; ++i) {
          const int n = ty + kThreadsY * i;
          float v = 0.0f;
          if (n < valid) {
            v = a[n * in + c] > 0.0f ? acc[i][j] : 0.0f;  // relu'(z) = [a > 0]
            dst[n * in + c] = v;
          }
          act_next[n * act_stride + c] = v;
        }
      }
    } else {
      float* dst = grad_input + (std::size_t(replica) * rows + row0) * in;
#pragma unroll
      for (int j = 0; j < kColsPerThread; ++j) {
        const int c = tx + kThreadsX * j;
        if (c >= in) continue;
#pragma unroll
        for (int i = 0; i < kRowsPerThread; ++i) {
          const int n = ty + kThreadsY * i;
          if (n < valid) dst[n * in + c] = acc[i][j];
        }
      }
    }
    float* const consumed = act;
    act = act_next;
    act_next = consumed;
  }
}

// Where layer l's G (out_l columns) and input activations a (in_l columns) live.
struct GradSources {
  const float* g[kMaxFusedLayers];
  std::int64_t g_replica_stride[kMaxFusedLayers];
  const float* a[kMaxFusedLayers];
  std::int64_t a_replica_stride[kMaxFusedLayers];
  int tile_begin[kMaxFusedLayers + 1];  // blocks of layer l: [tile_begin[l], tile_begin[l+1])
};

__global__ void __launch_bounds__(kGradThreads* kGradThreads)
    weight_grad_partial_kernel(MlpShape shape, GradSources src, int rows, int slices,
                               float* __restrict__ partial) {
  __shared__ float g_tile[kGradChunk][kGradTile];
  __shared__ float a_tile[kGradChunk][kGradTile];

  int l = 0;
  while (int(blockIdx.x) >= src.tile_begin[l + 1]) ++l;
  const int in = shape.in[l], out = shape.out[l];
  const int tiles_in = (in + kGradTile - 1) / kGradTile;
  const int local = blockIdx.x - src.tile_begin[l];
  const int o0 = (local / tiles_in) * kGradTile;
  const int i0 = (local % tiles_in) * kGradTile;
  const int slice = blockIdx.y, replica = blockIdx.z;
  const int n_begin = slice * kSliceRows;
  const int n_end = min(rows, n_begin + kSliceRows);
  const float* g = src.g[l] + replica * src.g_replica_stride[l];
  const float* a = src.a[l] + replica * src.a_replica_stride[l];

  const int tx = threadIdx.x, ty = threadIdx.y;
  const int tid = ty * kGradThreads + tx;
  float acc[kGradPerThread][kGradPerThread] = {};
  float acc_bias[kGradPerThread] = {};
  for (int n0 = n_begin; n0 < n_end; n0 += kGradChunk) {
    __syncthreads();
    for (int e = tid; e < kGradChunk * kGradTile; e += kGradThreads * kGradThreads) {
      const int nn = e / kGradTile, cc = e % kGradTile;
      const int n = n0 + nn;
      const bool row_ok = n < n_end;
      g_tile[nn][cc] = row_ok && o0 + cc < out ? g[std::size_t(n) * out + o0 + cc] : 0.0f;
      a_tile[nn][cc] = row_ok && i0 + cc < in ? a[std::size_t(n) * in + i0 + cc] : 0.0f;
    }
    __syncthreads();
#pragma unroll 8
    for (int nn = 0; nn < kGradChunk; ++nn) {
      float gv[kGradPerThread], av[kGradPerThread];
#pragma unroll
      for (int q = 0; q < kGradPerThread; ++q) {
        gv[q] = g_tile[nn][ty + kGradThreads * q];
        av[q] = a_tile[nn][tx + kGradThreads * q];
      }
#pragma unroll
      for (int q = 0; q < kGradPerThread; ++q) {
        acc_bias[q] += gv[q];
#pragma unroll
        for (int k = 0; k < kGradPerThread; ++k) acc[q][k] = fmaf(gv[q], av[k], acc[q][k]);
      }
    }
  }

  float* dst = partial + (std::size_t(replica) * slices + slice) * shape.stride;
#pragma unroll
  for (int q = 0; q < kGradPerThread; ++q) {
    const int o = o0 + ty + kGradThreads * q;
    if (o >= out) continue;
#pragma unroll
    for (int k = 0; k < kGradPerThread; ++k) {
      const int i = i0 + tx + kGradThreads * k;
      if (i < in) dst[shape.weight_offset[l] + std::size_t(o) * in + i] = acc[q][k];
    }
    if (i0 == 0 && tx == 0) dst[shape.bias_offset[l] + o] = acc_bias[q];
  }
}

__global__ void weight_grad_reduce_kernel(MlpShape shape, int slices,
                                          const float* __restrict__ partial,
                                          float* __restrict__ grad) {
  const std::int64_t j = std::int64_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (j >= shape.stride) return;
  const int replica = blockIdx.y;
  bool real = false;  // padding floats were never written to `partial`
  for (int l = 0; l < shape.num_layers; ++l) {
    const std::int64_t w = shape.weight_offset[l], b = shape.bias_offset[l];
    real |= (j >= w && j < w + std::int64_t(shape.in[l]) * shape.out[l]) ||
            (j >= b && j < b + shape.out[l]);
  }
  float sum = 0.0f;
  if (real) {
    const float* p = partial + std::size_t(replica) * slices * shape.stride + j;
    for (int s = 0; s < slices; ++s) sum += p[std::size_t(s) * shape.stride];
  }
  grad[std::size_t(replica) * shape.stride + j] = sum;
}

}  // namespace

void configure_mlp_backward() {
  MlpShape widest;
  widest.max_width = kMaxFusedWidth;
  GLADIUS_CUDA_CHECK(cudaFuncSetAttribute(mlp_backward_data_kernel,
                                          cudaFuncAttributeMaxDynamicSharedMemorySize,
                                          int(mlp_shared_bytes(widest))));
}

std::size_t mlp_backward_workspace_floats(const MlpShape& shape, int replicas, int rows) {
  return std::size_t(replicas) * rows * shape.hidden_total +
         std::size_t(replicas) * slices_for(rows) * shape.stride;
}

void mlp_backward(const MlpShape& shape, int replicas, int rows, const float* params,
                  const float* input, std::size_t input_replica_stride, const float* hidden,
                  const float* grad_output, float* grad_params, float* grad_input, float* workspace,
                  cudaStream_t stream) {
  const int layers = shape.num_layers;
  float* delta = workspace;
  float* partial = workspace + std::size_t(replicas) * rows * shape.hidden_total;

  if (layers > 1 || grad_input != nullptr) {
    const dim3 grid((rows + kTileRows - 1) / kTileRows, replicas);
    mlp_backward_data_kernel<<<grid, dim3(kThreadsX, kThreadsY), mlp_shared_bytes(shape), stream>>>(
        shape, rows, params, hidden, grad_output, delta, grad_input);
    GLADIUS_CUDA_CHECK_LAUNCH();
  }

  GradSources src{};
  const std::int64_t cache_stride = std::int64_t(rows) * shape.hidden_total;
  src.tile_begin[0] = 0;
  for (int l = 0; l < layers; ++l) {
    if (l == layers - 1) {
      src.g[l] = grad_output;
      src.g_replica_stride[l] = std::int64_t(rows) * shape.out[l];
    } else {
      src.g[l] = delta + rows * shape.hidden_offset[l];
      src.g_replica_stride[l] = cache_stride;
    }
    if (l == 0) {
      src.a[l] = input;
      src.a_replica_stride[l] = std::int64_t(input_replica_stride);
    } else {
      src.a[l] = hidden + rows * shape.hidden_offset[l - 1];
      src.a_replica_stride[l] = cache_stride;
    }
    const int tiles =
        ((shape.out[l] + kGradTile - 1) / kGradTile) * ((shape.in[l] + kGradTile - 1) / kGradTile);
    src.tile_begin[l + 1] = src.tile_begin[l] + tiles;
  }
  for (int l = layers; l < kMaxFusedLayers; ++l) src.tile_begin[l + 1] = src.tile_begin[l];

  const int slices = slices_for(rows);
  weight_grad_partial_kernel<<<dim3(src.tile_begin[layers], slices, replicas),
                               dim3(kGradThreads, kGradThreads), 0, stream>>>(shape, src, rows,
                                                                              slices, partial);
  GLADIUS_CUDA_CHECK_LAUNCH();

  constexpr int kReduceThreads = 256;
  const dim3 reduce_grid(unsigned((shape.stride + kReduceThreads - 1) / kReduceThreads), replicas);
  weight_grad_reduce_kernel<<<reduce_grid, kReduceThreads, 0, stream>>>(shape, slices, partial,
                                                                        grad_params);
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
