// The CPU backend's MLP passes over one chunk of rows (docs/DESIGN.md §1.6, §4): the forward
// runs every layer of the chunk before the next chunk starts, and the backward runs the whole
// data chain of the chunk, writing the chunk's weight and bias gradients into a slice of its own.
// A pass over a batch is a set of chunk tasks with no barrier between layers, then (backward) a
// reduce of the slices in chunk order.
//
// The chunks are kChunkRows rows, whatever the thread count, and the reduce adds slice 0, 1, 2,
// ... in that order, so the gradients do not depend on the number of threads or replicas; a
// forward row's result depends on that row alone.
#pragma once

#include <cstddef>
#include <vector>

#include "gladius/mlp.hpp"
#include "host/cpu/gemm_kernels.hpp"

namespace gladius::cpu {

constexpr int kChunkRows = 128;

inline int chunk_count(int rows) {
  return (rows + kChunkRows - 1) / kChunkRows;
}

// One replica's weights packed for gemm_kernels.hpp: W_l^T for the forward (B = W^T, K = in),
// W_l for the backward's input gradient (B = W, K = out).
class PackedWeights {
 public:
  void pack_forward(const MlpLayout& layout, const float* params);
  // Layer 0's W is packed only with `first_layer` (needed for an input gradient).
  void pack_backward(const MlpLayout& layout, const float* params, bool first_layer);
  const float* forward(int layer) const { return forward_.data() + forward_offsets_[layer]; }
  const float* backward(int layer) const { return backward_.data() + backward_offsets_[layer]; }

 private:
  std::vector<float> forward_, backward_;
  std::vector<std::size_t> forward_offsets_, backward_offsets_;
};

// Per-thread scratch of a backward chunk: two gradient blocks and the packed activations.
struct ChunkScratch {
  std::vector<float> grad[2];
  std::vector<float> panels;
  void reserve_for(const MlpLayout& layout);
};

// Rows [row0, row0 + count) of a forward over `rows` rows of one replica: input, hidden and
// output point at the replica's row 0 (the layouts of Backend::mlp_forward).
void forward_chunk(GemmFunction gemm, const MlpLayout& layout, const PackedWeights& weights,
                   const float* params, int rows, int row0, int count, const float* input,
                   float* hidden, float* output);

// The backward of rows [row0, row0 + count): writes the chunk's whole gradient slice
// (layout.stride() floats, padding 0) and, when grad_input is not null, the chunk's rows of
// dL/dinput (grad_input points at the replica's row 0). `weights` needs pack_backward; params
// (the replica's, unpacked) gives the layer-norm gains.
void backward_chunk(GemmFunction gemm, const MlpLayout& layout, const PackedWeights& weights,
                    const float* params, int rows, int row0, int count, const float* input,
                    const float* hidden, const float* grad_output, float* gradient_slice,
                    float* grad_input, ChunkScratch& scratch);

// A whole forward / backward of one replica on the calling thread: the chunks above one after
// another with the best product for this CPU (best_gemm), so the numbers are those of the
// backend's threaded passes. Packed weights and slices live in thread-local buffers that only
// grow, so repeated calls do not allocate.
void forward_rows(const MlpLayout& layout, int rows, const float* params, const float* input,
                  float* hidden, float* output);
void backward_rows(const MlpLayout& layout, int rows, const float* params, const float* input,
                   const float* hidden, const float* grad_output, float* grad_params,
                   float* grad_input);

// out[j] = slices[0][j] + slices[1][j] + ... (in that order) for j in [begin, end); slice s at
// slices + s * stride.
void reduce_slices(const float* slices, int count, std::size_t stride, std::size_t begin,
                   std::size_t end, float* out);

}  // namespace gladius::cpu
