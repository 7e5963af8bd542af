// The Backend operations that are compositions of others, as every backend may run them.
#include <stdexcept>
#include <string>
#include <utility>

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

void Backend::require_ascent_update_args(const MlpLayout& layout, const AscentArgs& loss,
                                         const float* grad_params, const AdamArgs& adam) {
  const std::pair<const char*, const void*> buffers[] = {
      {"adam.params", adam.params}, {"adam.m", adam.m},
      {"adam.v", adam.v},           {"adam.step_size", adam.step_size},
      {"adam.step", adam.step},     {"adam.schedule_clock", adam.schedule_clock}};
  for (const auto& [name, pointer] : buffers) {
    if (pointer == nullptr)
      throw std::invalid_argument(std::string("ascent_update: ") + name +
                                  " is null (every Adam buffer must be given, before any "
                                  "launch)");
  }
  if (adam.grads != grad_params)
    throw std::invalid_argument(
        "ascent_update: adam.grads must be grad_params (Adam steps on the gradient just "
        "computed)");
  if (adam.replicas != loss.replicas)
    throw std::invalid_argument("ascent_update: adam.replicas (" + std::to_string(adam.replicas) +
                                ") must equal loss.replicas (" + std::to_string(loss.replicas) +
                                ")");
  if (adam.stride != layout.stride())
    throw std::invalid_argument("ascent_update: adam.stride (" + std::to_string(adam.stride) +
                                ") must be the layout's stride (" +
                                std::to_string(layout.stride()) + ")");
}

void Backend::ascent_update(const MlpLayout& layout, const float* input,
                            std::size_t input_replica_stride, float* hidden, float* output,
                            const AscentArgs& loss, float* grad_params, const AdamArgs& adam) {
  require_ascent_update_args(layout, loss, grad_params, adam);
  ascent_gradient(layout, adam.params, input, input_replica_stride, hidden, output, loss,
                  grad_params);
  adam_step(adam);
}

}  // namespace gladius
