// The Backend operations that are compositions of others, as every backend may run them.
#include <stdexcept>

#include "gladius/backend.hpp"

namespace gladius {

void Backend::ascent_gradient(const MlpLayout& layout, const float* params, const float* input,
                              std::size_t input_replica_stride, float* hidden, float* output,
                              const AscentArgs& loss, float* grad_params) {
  if (loss.xi != output)
    throw std::invalid_argument(
        "ascent_gradient: loss.xi must be the forward's output buffer (the loss reads xi(s) "
        "from it)");
  mlp_forward(layout, loss.replicas, loss.batch, params, input, input_replica_stride, hidden,
              output);
  soft_bellman_ascent(loss);
  mlp_backward(layout, loss.replicas, loss.batch, params, input, input_replica_stride, hidden,
               loss.grad_xi, grad_params, nullptr);
}

}  // namespace gladius
