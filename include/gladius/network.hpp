// One network of R replicas resident on a backend (docs/DESIGN.md sections 2.3 and 2.5): its
// layout, parameters, gradients, Adam moments and per-replica step sizes, every array
// replica-major in the MlpLayout. Every trainer holds its networks as these, so that state
// export, restore, evaluation and Adam are written once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/mlp.hpp"

namespace gladius {

struct Network {
  // Allocates R x stride parameters (zero) and, when `step_counter` >= 0, gradients, both Adam
  // moments (zero) and R step sizes. `step_counter` is the index, among the trainer's device
  // counters, of the network's Adam step count; -1 makes a network Adam does not train (CQL's
  // target), which holds parameters only.
  Network(Backend& backend, std::string name, const MlpSpec& spec, int replicas, int step_counter);

  std::string name;
  MlpLayout layout;
  int replicas = 0;
  int step_counter = -1;
  DeviceArray<float> params, grads, adam_m, adam_v;
  DeviceArray<StepSize> step_size;

  bool optimized() const { return step_counter >= 0; }
  std::size_t stride() const { return layout.stride(); }
  std::size_t total() const { return layout.stride() * static_cast<std::size_t>(replicas); }
  float* replica_params(int replica) const {
    return params.data() + static_cast<std::size_t>(replica) * layout.stride();
  }

  // Orthogonal initialisation of every replica from its seed (one per replica), then the
  // per-replica step sizes; each replica's output biases start at `output_bias[r]` when given.
  void initialise(Backend& backend, const std::vector<std::uint64_t>& seeds, float gain,
                  const std::vector<StepSize>& step_sizes,
                  const std::vector<float>& output_bias = {});
  // One Adam step of every replica on the backend (docs/DESIGN.md section 1.7): the step count
  // is counters[step_counter], the schedules' clock counters[0] (the iteration).
  void adam_step(Backend& backend, const AdamConfig& config, std::int64_t* counters) const;
};

}  // namespace gladius
