// A network's shape as the fused MLP kernels take it: a fixed-size table passed by value as a
// kernel parameter (no device allocation), filled from gladius::MlpLayout on the host.
#pragma once

#include <cstdint>

namespace gladius::kernels {

// The fused kernels keep a batch tile's activations in shared memory, at most this wide.
inline constexpr int kMaxFusedWidth = 256;
// Affine layers the shape table holds (hidden layers + 1).
inline constexpr int kMaxFusedLayers = 8;

struct MlpShape {
  int num_layers = 0;
  int max_width = 0;              // max of input_dim, every hidden width and output_dim
  std::int64_t stride = 0;        // floats per replica of the flat parameter block
  std::int64_t hidden_total = 0;  // floats per row of the activation cache
  int in[kMaxFusedLayers] = {};
  int out[kMaxFusedLayers] = {};
  std::int64_t weight_offset[kMaxFusedLayers] = {};
  std::int64_t bias_offset[kMaxFusedLayers] = {};
  // Per row-block offset of hidden layer l's activations: rows * hidden_offset[l].
  std::int64_t hidden_offset[kMaxFusedLayers] = {};
};

}  // namespace gladius::kernels
