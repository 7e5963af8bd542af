#include "gladius/network.hpp"

#include <stdexcept>
#include <utility>

#include "host/core/trainer_support.hpp"

namespace gladius {

Network::Network(Backend& backend, std::string name_, const MlpSpec& spec, int replicas_,
                 int step_counter_)
    : name(std::move(name_)), layout(spec), replicas(replicas_), step_counter(step_counter_) {
  params = backend.allocate_array<float>(total());
  if (!optimized()) return;
  grads = backend.allocate_array<float>(total());
  adam_m = backend.allocate_array<float>(total());
  adam_v = backend.allocate_array<float>(total());
  step_size = backend.allocate_array<StepSize>(static_cast<std::size_t>(replicas));
}

void Network::initialise(Backend& backend, const std::vector<std::uint64_t>& seeds, float gain,
                         const std::vector<StepSize>& step_sizes,
                         const std::vector<float>& output_bias) {
  const std::size_t R = static_cast<std::size_t>(replicas);
  if (seeds.size() != R || (optimized() && step_sizes.size() != R) ||
      (!output_bias.empty() && output_bias.size() != R)) {
    throw std::logic_error("Network::initialise: one seed, step size and bias per replica");
  }
  std::vector<float> init(total());
  for (std::size_t r = 0; r < R; ++r) {
    float* block = init.data() + r * stride();
    orthogonal_init(layout, seeds[r], gain, block);
    if (!output_bias.empty() && output_bias[r] != 0.0f)
      set_output_bias(layout, output_bias[r], block);
  }
  upload(backend, params, init);
  if (optimized()) upload(backend, step_size, step_sizes);
}

void Network::adam_step(Backend& backend, const AdamConfig& config, std::int64_t* counters) const {
  if (!optimized()) throw std::logic_error("Network::adam_step: " + name + " has no optimizer");
  backend.adam_step(AdamArgs{replicas, stride(), params.data(), grads.data(), adam_m.data(),
                             adam_v.data(), step_size.data(), config, counters + step_counter,
                             counters});
}

}  // namespace gladius
