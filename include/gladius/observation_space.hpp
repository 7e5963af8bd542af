// The observation space of each environment of gladius/envs.hpp, as Gymnasium declares it
// (its `observation_space`, a float32 Box): what an observation may hold, per dimension.
#pragma once

#include <string_view>
#include <vector>

namespace gladius {

// Per-dimension bounds, observation_dim() entries each; +-infinity where unbounded (CartPole's
// velocities, as Gymnasium 1.x declares them).
struct ObservationBox {
  std::vector<float> low;
  std::vector<float> high;
};

// The Box of a known environment id (known_env_ids()); anything else throws
// std::invalid_argument listing the known ids.
ObservationBox observation_box(std::string_view env_id);

}  // namespace gladius
