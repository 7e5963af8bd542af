// The weight stream of the fused MLP kernels: every layer's weights, chunk after chunk of
// kChunk reduction entries, copied global -> shared with cp.async into a ring of kStages chunk
// buffers. kStages - 1 chunks are always in flight ahead of the one being multiplied, across
// layer boundaries, so a tile waits for weights once (the first chunk) instead of once per
// chunk. No registers are spent on staging.
#pragma once

#include "kernels/mlp_shape.hpp"
#include "kernels/tile_matmul.cuh"

namespace gladius::kernels {

inline constexpr int kStages = 4;
static_assert(kMaxFusedWidth <= kTileThreads, "a chunk row of the widest layer has a thread each");

// Shared floats of the ring for layers up to `width` columns.
__host__ __device__ inline int weight_ring_floats(int width) {
  return kStages * weight_tile_floats(width);
}

__device__ __forceinline__ void cp_async_float(float* dst, const float* src, bool valid) {
  const unsigned address = static_cast<unsigned>(__cvta_generic_to_shared(dst));
  // src-size 0 fills the destination with zeros and reads nothing.
  asm volatile("cp.async.ca.shared.global [%0], [%1], 4, %2;\n" ::"r"(address), "l"(src),
               "r"(valid ? 4 : 0)
               : "memory");
}

__device__ __forceinline__ void cp_async_commit() {
  asm volatile("cp.async.commit_group;\n" ::: "memory");
}

template <int kPending>
__device__ __forceinline__ void cp_async_wait() {
  asm volatile("cp.async.wait_group %0;\n" ::"n"(kPending) : "memory");
}

// Streams the layers first, first + step, ..., last (step +1 for the forward, -1 for the
// backward chain) of one replica's parameters. Per layer l the chunked operand is
//   kTransposed = false: B(c, k) = W_l[c * in + k], depth = in_l, cols = out_l (forward X W^T)
//   kTransposed = true:  B(c, k) = W_l[k * in + c], depth = out_l, cols = in_l (backward G W)
// stored as tile[c * kWeightTileStride + kk] = B(c, k0 + kk), zero past depth.
// Use: start(); then per chunk, in stream order: wait(); multiply chunk(); release().
template <bool kTransposed>
class WeightChunkPipeline {
 public:
  __device__ WeightChunkPipeline(const MlpShape& shape, const float* params, int first, int last,
                                 float* ring, int max_width)
      : shape_(shape),
        params_(params),
        ring_(ring),
        slot_floats_(weight_tile_floats(max_width)),
        issue_layer_(first),
        last_(last),
        step_(first <= last ? 1 : -1) {}

  __device__ void start() {
    for (int s = 0; s < kStages - 1; ++s) issue();
  }

  // Waits until the next chunk has landed for every thread of the block (a block barrier: the
  // previous chunk and everything written to shared memory before the call are then visible),
  // and puts one more chunk in flight, into the buffer the previous chunk was read from.
  __device__ void wait() {
    cp_async_wait<kStages - 2>();
    __syncthreads();
    issue();
  }

  // The chunk the last wait() made ready.
  __device__ const float* chunk() const { return ring_ + (consumed_ % kStages) * slot_floats_; }

  __device__ void release() { ++consumed_; }

 private:
  __device__ int depth(int l) const { return kTransposed ? shape_.out[l] : shape_.in[l]; }
  __device__ int cols(int l) const { return kTransposed ? shape_.in[l] : shape_.out[l]; }

  // Copies the chunk at the issue cursor (if any is left) into its ring buffer and commits one
  // cp.async group (an empty one past the end, so that the wait count stays uniform).
  __device__ void issue() {
    if (issue_layer_ != last_ + step_) {
      const int l = issue_layer_, in = shape_.in[l];
      const int d = depth(l), c_count = cols(l);
      const int kn = min(kChunk, d - issue_k0_);
      const float* w = params_ + shape_.weight_offset[l];
      float* tile = ring_ + (issued_ % kStages) * slot_floats_;
      const int tid = threadIdx.y * blockDim.x + threadIdx.x;
      if constexpr (kTransposed) {
        // Thread tid copies column c = tid % c_count of the rows kk = tid / c_count + m * step:
        // consecutive threads read consecutive c of one row of W (coalesced), and the index
        // arithmetic is one division per chunk instead of one per float.
        const int step = kTileThreads / c_count;  // >= 1: c_count <= kMaxFusedWidth
        const int c = tid % c_count;
        const int first_kk = tid < step * c_count ? tid / c_count : kChunk;  // the rest idle
        for (int kk = first_kk; kk < kChunk; kk += step) {
          const bool valid = kk < kn;
          const int k = issue_k0_ + (valid ? kk : 0);
          cp_async_float(tile + c * kWeightTileStride + kk, w + k * in + c, valid);
        }
      } else {
        // Thread tid copies entry kk = tid % kChunk of the columns c = tid / kChunk + m * step:
        // consecutive threads read consecutive k of one row of W (coalesced).
        constexpr int kStep = kTileThreads / kChunk;
        const int kk = tid % kChunk;
        const bool valid = kk < kn;
        const int k = issue_k0_ + (valid ? kk : 0);
        for (int c = tid / kChunk; c < c_count; c += kStep)
          cp_async_float(tile + c * kWeightTileStride + kk, w + c * in + k, valid);
      }
      ++issued_;
      issue_k0_ += kChunk;
      if (issue_k0_ >= d) {
        issue_k0_ = 0;
        issue_layer_ += step_;
      }
    }
    cp_async_commit();
  }

  const MlpShape& shape_;
  const float* params_;
  float* ring_;
  int slot_floats_;
  int issue_layer_;
  int issue_k0_ = 0;
  int last_;
  int step_;
  int issued_ = 0;
  int consumed_ = 0;
};

}  // namespace gladius::kernels
