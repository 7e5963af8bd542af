// The Backend operations that are compositions of others, as every backend may run them.
#include <stdexcept>
#include <string>

#include "gladius/backend.hpp"
#include "gladius/mlp.hpp"

namespace gladius {

void Backend::require_ascent_gradient_buffers(const MlpLayout& layout, const float* output,
                                              const AscentArgs& loss) {
  if (loss.xi != output)
    throw std::invalid_argument(
        "ascent_gradient: loss.xi must be the forward's output buffer (the loss reads xi(s) "
        "from it)");
  if (layout.spec().output_dim != loss.actions)
    throw std::invalid_argument("ascent_gradient: the layout's output_dim (" +
                                std::to_string(layout.spec().output_dim) +
                                ") must equal loss.actions (" + std::to_string(loss.actions) + ")");
}

void Backend::ascent_gradient(const MlpLayout& layout, const float* params, const float* input,
                              std::size_t input_replica_stride, float* hidden, float* output,
                              const AscentArgs& loss, float* grad_params) {
  require_ascent_gradient_buffers(layout, output, loss);
  mlp_forward(layout, loss.replicas, loss.batch, params, input, input_replica_stride, hidden,
              output);
  soft_bellman_ascent(loss);
  mlp_backward(layout, loss.replicas, loss.batch, params, input, input_replica_stride, hidden,
               loss.grad_xi, grad_params, nullptr);
}

}  // namespace gladius
