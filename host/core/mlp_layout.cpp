#include <stdexcept>
#include <string>

#include "gladius/mlp.hpp"

namespace gladius {
namespace {

std::size_t align_up(std::size_t n) {
  return (n + MlpLayout::kAlignFloats - 1) / MlpLayout::kAlignFloats * MlpLayout::kAlignFloats;
}

}  // namespace

void MlpSpec::validate() const {
  if (input_dim <= 0) {
    throw std::invalid_argument("MLP input_dim must be positive, got " + std::to_string(input_dim));
  }
  if (output_dim <= 0) {
    throw std::invalid_argument("MLP output_dim must be positive, got " +
                                std::to_string(output_dim));
  }
  for (std::size_t i = 0; i < hidden.size(); ++i) {
    if (hidden[i] <= 0 || hidden[i] > kMaxWidth) {
      throw std::invalid_argument("MLP hidden layer " + std::to_string(i) + " has width " +
                                  std::to_string(hidden[i]) + "; widths must be in [1, " +
                                  std::to_string(kMaxWidth) + "]");
    }
  }
}

std::string MlpSpec::describe() const {
  std::string s = std::to_string(input_dim);
  for (int h : hidden) s += "-" + std::to_string(h);
  s += "-" + std::to_string(output_dim);
  return normalizes() ? s + " layer-norm" : s;
}

MlpLayout::MlpLayout(MlpSpec spec) : spec_(std::move(spec)) {
  spec_.validate();
  std::size_t offset = 0;
  int in = spec_.input_dim;
  max_width_ = in;
  auto add_layer = [&](int out, bool normalized) {
    LayerSlice layer{in, out, offset, 0};
    offset = align_up(offset + static_cast<std::size_t>(in) * out);
    layer.bias_offset = offset;
    offset = align_up(offset + static_cast<std::size_t>(out));
    num_parameters_ += static_cast<std::size_t>(in) * out + out;
    if (normalized) {
      layer.normalized = true;
      layer.gain_offset = offset;
      offset = align_up(offset + static_cast<std::size_t>(out));
      num_parameters_ += static_cast<std::size_t>(out);
    }
    layers_.push_back(layer);
    max_width_ = out > max_width_ ? out : max_width_;
    in = out;
  };
  for (int width : spec_.hidden) {
    hidden_offsets_.push_back(hidden_total_);
    hidden_total_ += static_cast<std::size_t>(width);
    add_layer(width, spec_.layer_norm);
  }
  add_layer(spec_.output_dim, false);
  stride_ = offset;
  if (spec_.layer_norm) {
    // After every layer's activations: every layer's x_hat, then every layer's 1 / sigma.
    const std::size_t activations = hidden_total_;
    for (std::size_t l = 0; l < spec_.hidden.size(); ++l) {
      normalized_offsets_.push_back(activations + hidden_offsets_[l]);
      inverse_sigma_offsets_.push_back(2 * activations + l);
    }
    hidden_total_ = 2 * activations + spec_.hidden.size();
  }
}

}  // namespace gladius
