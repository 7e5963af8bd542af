// Multi-layer perceptron shape and the flat parameter layout shared by every backend.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace gladius {

// A ReLU MLP: input_dim -> hidden[0] -> ... -> hidden[k-1] -> output_dim.
// ReLU follows every hidden layer; the output layer is linear. An empty hidden list is a
// linear model (one affine layer).
//
// With layer_norm, every hidden layer normalises its pre-activation over its units before the
// ReLU (Ba et al. 2016), with a learned gain g and shift b per unit:
//   z = x W^T,  x_hat = (z - mean(z)) / sqrt(var(z) + kLayerNormEpsilon),  h = max(g x_hat + b, 0)
// (the layer's bias is the shift: a bias added to z would be removed by the mean). The output
// layer stays affine, so |Q| is bounded by the output weights' norm times sqrt(width) plus
// the output bias, whatever the input.
struct MlpSpec {
  int input_dim = 0;
  std::vector<int> hidden;
  int output_dim = 0;
  bool layer_norm = false;

  // Throws std::invalid_argument naming the bad field when a dimension is not positive or a
  // hidden width exceeds kMaxWidth.
  void validate() const;
  // "8-128-128-4" style description, used in logs and checkpoints.
  std::string describe() const;
  bool operator==(const MlpSpec&) const = default;
  // Whether any layer is normalised: layer_norm with at least one hidden layer.
  bool normalizes() const { return layer_norm && !hidden.empty(); }

  static constexpr int kMaxWidth = 4096;
  // As torch.nn.LayerNorm's default.
  static constexpr float kLayerNormEpsilon = 1e-5f;
};

// Offsets of one affine layer inside a replica's flat parameter block.
struct LayerSlice {
  int in = 0;
  int out = 0;
  std::size_t weight_offset = 0;  // out x in, row-major: W[o * in + i]
  std::size_t bias_offset = 0;    // out (with layer norm: the shift b)
  // With layer norm, a hidden layer's gain g (out floats); normalized is false on the output
  // layer and without layer norm, and gain_offset is then 0.
  bool normalized = false;
  std::size_t gain_offset = 0;
};

// Flat layout of one network's parameters. For each layer l in order: W_l (out_l x in_l,
// row-major), b_l (out_l), and with layer norm a hidden layer's gain g_l (out_l). Every tensor
// starts on a multiple of kAlignFloats floats (128 bytes) so kernels can use 16-byte vector loads;
// padding floats are zero and receive zero gradient. Replica r's block starts at r * stride(). The
// same layout is used for the gradients and for both Adam moments, so Adam is one pass over a flat
// buffer.
class MlpLayout {
 public:
  static constexpr std::size_t kAlignFloats = 32;

  explicit MlpLayout(MlpSpec spec);

  const MlpSpec& spec() const { return spec_; }
  const std::vector<LayerSlice>& layers() const { return layers_; }
  int num_layers() const { return static_cast<int>(layers_.size()); }
  // Floats per replica (a multiple of kAlignFloats).
  std::size_t stride() const { return stride_; }
  // Number of real (non-padding) parameters per replica.
  std::size_t num_parameters() const { return num_parameters_; }
  // Floats per row of the activation cache: the sum of hidden widths, and with layer norm twice
  // that plus one per hidden layer (the normalised pre-activations and 1 / sigma per row, which
  // the backward needs).
  std::size_t hidden_total() const { return hidden_total_; }
  // Offset (in floats, per row-block) of hidden layer l's activations inside the cache of a
  // batch of `rows` rows: layer l occupies rows * hidden[l] floats starting at
  // rows * hidden_offset(l).
  std::size_t hidden_offset(int hidden_layer) const { return hidden_offsets_.at(hidden_layer); }
  // With layer norm: where hidden layer l's x_hat (rows * hidden[l] floats) and its 1 / sigma
  // (rows floats) start in the same cache, in the same units as hidden_offset.
  std::size_t normalized_offset(int hidden_layer) const {
    return normalized_offsets_.at(hidden_layer);
  }
  std::size_t inverse_sigma_offset(int hidden_layer) const {
    return inverse_sigma_offsets_.at(hidden_layer);
  }
  int max_width() const { return max_width_; }

 private:
  MlpSpec spec_;
  std::vector<LayerSlice> layers_;
  std::vector<std::size_t> hidden_offsets_;
  std::vector<std::size_t> normalized_offsets_, inverse_sigma_offsets_;
  std::size_t stride_ = 0;
  std::size_t num_parameters_ = 0;
  std::size_t hidden_total_ = 0;
  int max_width_ = 0;
};

// Orthogonal initialisation (Saxe et al. 2014, as torch.nn.init.orthogonal_) of every weight
// matrix with the given gain, zero biases, layer-norm gains of 1 and zero padding. Deterministic
// for a seed on every platform (Philox + Box-Muller, no std:: distributions). Writes
// layout.stride() floats.
void orthogonal_init(const MlpLayout& layout, std::uint64_t seed, float gain, float* params);

}  // namespace gladius
