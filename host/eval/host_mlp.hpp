// One MLP with its parameters on the host, run by the CPU reference kernels: PPO's networks are
// small and stepped one observation at a time, where a Backend round trip buys nothing.
#pragma once

#include <algorithm>
#include <cstddef>
#include <utility>
#include <vector>

#include "gladius/mlp.hpp"
#include "host/cpu/mlp_reference.hpp"

namespace gladius::eval {

class HostMlp {
 public:
  explicit HostMlp(MlpSpec spec) : layout_(std::move(spec)), params_(layout_.stride(), 0.0f) {}
  HostMlp(MlpSpec spec, std::vector<float> params)
      : layout_(std::move(spec)), params_(std::move(params)) {}

  const MlpLayout& layout() const { return layout_; }
  std::vector<float>& params() { return params_; }
  const std::vector<float>& params() const { return params_; }
  int output_dim() const { return layout_.spec().output_dim; }

  // output = MLP(input) for `rows` rows; the activations stay in this object for backward().
  void forward(const float* input, int rows, float* output) {
    hidden_.resize(
        std::max<std::size_t>(1, static_cast<std::size_t>(rows) * layout_.hidden_total()));
    cpu::mlp_forward_reference<float>(layout_, rows, params_.data(), input, hidden_.data(), output);
  }
  // grad (stride floats, overwritten) of sum(output . grad_output) for the last forward's rows.
  void backward(const float* input, int rows, const float* grad_output, float* grad) const {
    cpu::mlp_backward_reference<float>(layout_, rows, params_.data(), input, hidden_.data(),
                                       grad_output, grad, nullptr);
  }

 private:
  MlpLayout layout_;
  std::vector<float> params_;
  std::vector<float> hidden_;
};

}  // namespace gladius::eval
