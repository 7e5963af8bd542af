// Fused MLP backward with a deterministic reduction over the batch.
//
// With G_L = dOut/dy (grad_output) and a_0 = x, for l = L .. 1:
//   dW_l = G_l^T a_{l-1},   db_l = sum_n G_l[n],   G_{l-1} = (G_l W_l) * [a_{l-1} > 0]
// and grad_input = G_1 W_1 (no ReLU on the input).
//
// Three launches:
//   1. mlp_backward_data_kernel: the chain G_L -> G_1 (and grad_input) of a row tile in one
//      kernel, the same shared-memory ping-pong as the forward; writes G_l of every hidden
//      layer to the workspace in the hidden-cache layout.
//   2. weight_grad_partial_kernel: per (64 x 64 tile of dW_l, slice of kSliceRows rows, replica) a
//      register-tiled G^T a over the slice in a fixed order; tiles at input column 0 also sum
//      db. Partial sums go to the workspace, one parameter block per (replica, slice).
//   3. weight_grad_reduce_kernel: grad = sum over slices in slice order; padding floats = 0.
// Launches 2 and 3 are mlp_weight_gradients, which kernels/ascent_gradient.cu shares. (Summing
// the slices in the partial kernel's last block per tile, by block ticket, saved the third
// launch but measured slower: see bench/RESULTS.md.)
// No atomics: every sum has one fixed order, and the slicing depends on `rows` only, so a
// replica's gradient has the same bits whatever the number of replicas beside it.
#include <algorithm>

#include "kernels/cuda_check.hpp"
#include "kernels/fused_launch.cuh"
#include "kernels/fused_layer_chain.cuh"
#include "kernels/kernels.hpp"
#include "kernels/tile_matmul.cuh"
#include "kernels/weight_chunk_pipeline.cuh"

namespace gladius::kernels {
namespace {

inline constexpr int kGradTile = 64;     // dW tile edge (outputs x inputs)
inline constexpr int kGradChunk = 32;    // rows staged per __syncthreads
inline constexpr int kSliceRows = 128;   // rows per partial sum
inline constexpr int kGradThreads = 16;  // per block edge: 16 x 16 threads, 4 x 4 outputs each
inline constexpr int kGradPerThread = kGradTile / kGradThreads;

int slices_for(int rows) {
  return (rows + kSliceRows - 1) / kSliceRows;
}

template <int kRows>
__global__ void __launch_bounds__(kTileThreads)
    mlp_backward_data_kernel(MlpShape shape, int rows, const float* __restrict__ params,
                             const float* __restrict__ hidden,
                             const float* __restrict__ grad_output, float* __restrict__ delta,
                             float* __restrict__ grad_input) {
  extern __shared__ float4 shared4[];
  FusedTileMemory<kRows> memory(reinterpret_cast<float*>(shared4), shape.max_width);
  float* act = memory.act;            // this layer's input tile
  float* act_next = memory.act_next;  // its output (the next layer's input)

  const TilePlace place = this_block_tile<kRows>(rows);
  const float* p = params + place.replica * shape.stride;
  const int last = shape.num_layers - 1;
  const int lowest = grad_input != nullptr ? 0 : 1;
  WeightChunkPipeline<true> weights(shape, p, last, lowest, memory.w_ring, shape.max_width);
  weights.start();

  const int out_last = shape.out[last];
  load_padded_tile<kRows>(act, memory.act_stride,
                          grad_output + (std::size_t(place.replica) * rows + place.row0) * out_last,
                          out_last, place.valid);
  backward_data_chain<kRows>(shape, place, lowest, weights, act, act_next, memory.act_stride,
                             hidden, delta, grad_input);
}

// Where layer l's G (out_l columns) and input activations a (in_l columns) live.
struct GradSources {
  const float* g[kMaxFusedLayers];
  std::int64_t g_replica_stride[kMaxFusedLayers];
  const float* a[kMaxFusedLayers];
  std::int64_t a_replica_stride[kMaxFusedLayers];
  int tile_begin[kMaxFusedLayers + 1];  // blocks of layer l: [tile_begin[l], tile_begin[l+1])
};

// A kGradChunk x kGradTile chunk of G (or a) in registers: every load is issued before the
// first is used, and the next chunk's loads fly while the current one is multiplied.
struct GradChunkStage {
  static constexpr int kPerThread = kGradChunk * kGradTile / (kGradThreads * kGradThreads);
  float v[kPerThread];

  // Rows [n0, n0 + kGradChunk) (zero at or past n_end), columns [c0, c0 + kGradTile) of the
  // row-major `width`-column matrix m (zero at or past width).
  __device__ __forceinline__ void load(const float* __restrict__ m, int width, int c0, int n0,
                                       int n_end, int tid) {
#pragma unroll
    for (int q = 0; q < kPerThread; ++q) {
      const int e = tid + q * kGradThreads * kGradThreads;
      const int nn = e / kGradTile, cc = e - nn * kGradTile;
      const int n = n0 + nn;
      v[q] = n < n_end && c0 + cc < width ? m[std::size_t(n) * width + c0 + cc] : 0.0f;
    }
  }

  __device__ __forceinline__ void store(float (&tile)[kGradChunk][kGradTile], int tid) const {
#pragma unroll
    for (int q = 0; q < kPerThread; ++q) {
      const int e = tid + q * kGradThreads * kGradThreads;
      tile[e / kGradTile][e % kGradTile] = v[q];
    }
  }
};

// Thread (tx, ty) owns outputs o0 + 4 ty + q and inputs i0 + 4 tx + k (q, k < 4), read from
// the staged chunks as float4s. Every sum runs over the slice's rows in order.
__global__ void __launch_bounds__(kGradThreads* kGradThreads)
    weight_grad_partial_kernel(MlpShape shape, GradSources src, int rows, int slices,
                               float* __restrict__ partial) {
  __shared__ __align__(16) float g_tile[kGradChunk][kGradTile];
  __shared__ __align__(16) float a_tile[kGradChunk][kGradTile];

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
  GradChunkStage g_stage, a_stage;
  g_stage.load(g, out, o0, n_begin, n_end, tid);
  a_stage.load(a, in, i0, n_begin, n_end, tid);
  for (int n0 = n_begin; n0 < n_end; n0 += kGradChunk) {
    __syncthreads();  // the previous chunk is consumed
    g_stage.store(g_tile, tid);
    a_stage.store(a_tile, tid);
    __syncthreads();
    if (n0 + kGradChunk < n_end) {
      g_stage.load(g, out, o0, n0 + kGradChunk, n_end, tid);
      a_stage.load(a, in, i0, n0 + kGradChunk, n_end, tid);
    }
#pragma unroll 8
    for (int nn = 0; nn < kGradChunk; ++nn) {
      const float4 g4 = *reinterpret_cast<const float4*>(&g_tile[nn][kGradPerThread * ty]);
      const float4 a4 = *reinterpret_cast<const float4*>(&a_tile[nn][kGradPerThread * tx]);
      const float gv[kGradPerThread] = {g4.x, g4.y, g4.z, g4.w};
      const float av[kGradPerThread] = {a4.x, a4.y, a4.z, a4.w};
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
    const int o = o0 + kGradPerThread * ty + q;
    if (o >= out) continue;
#pragma unroll
    for (int k = 0; k < kGradPerThread; ++k) {
      const int i = i0 + kGradPerThread * tx + k;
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
#pragma unroll 4
    for (int s = 0; s < slices; ++s) sum += p[std::size_t(s) * shape.stride];
  }
  grad[std::size_t(replica) * shape.stride + j] = sum;
}

}  // namespace

void configure_mlp_backward() {
  allow_fused_shared_memory(
      [](auto tile) { return mlp_backward_data_kernel<decltype(tile)::value>; });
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
    launch_fused_tiles(
        shape, replicas, rows, [&](auto tile, dim3 grid, dim3 block, std::size_t bytes) {
          mlp_backward_data_kernel<decltype(tile)::value><<<grid, block, bytes, stream>>>(
              shape, rows, params, hidden, grad_output, delta, grad_input);
        });
  }

  mlp_weight_gradients(shape, replicas, rows, input, input_replica_stride, hidden, delta,
                       grad_output, grad_params, partial, stream);
}

void mlp_weight_gradients(const MlpShape& shape, int replicas, int rows, const float* input,
                          std::size_t input_replica_stride, const float* hidden, const float* delta,
                          const float* grad_output, float* grad_params, float* partial,
                          cudaStream_t stream) {
  const int layers = shape.num_layers;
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
