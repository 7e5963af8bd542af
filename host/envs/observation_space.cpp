// Gymnasium's observation_space of each environment, from the same constants as the dynamics.
#include "gladius/observation_space.hpp"

#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "gladius/envs.hpp"
#include "host/envs/acrobot.hpp"
#include "host/envs/cart_pole.hpp"

namespace gladius {

ObservationBox observation_box(std::string_view env_id) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  if (env_id == "CartPole-v1") {
    // Twice the termination thresholds, so that a terminal observation is still in the space;
    // the velocities are unbounded.
    const float x = static_cast<float>(envs::CartPole::kXThreshold * 2);
    const float theta = static_cast<float>(envs::CartPole::kThetaThreshold * 2);
    return {{-x, -kInf, -theta, -kInf}, {x, kInf, theta, kInf}};
  }
  if (env_id == "Acrobot-v1") {
    // cos and sin of both angles, then the clipped joint velocities.
    const float v1 = static_cast<float>(envs::Acrobot::kMaxVel1);
    const float v2 = static_cast<float>(envs::Acrobot::kMaxVel2);
    return {{-1, -1, -1, -1, -v1, -v2}, {1, 1, 1, 1, v1, v2}};
  }
  if (env_id == "LunarLander-v3") {
    // Position, velocity, angle, angular velocity, then the two leg-contact flags.
    const float angle = static_cast<float>(2 * std::numbers::pi);
    return {{-2.5f, -2.5f, -10, -10, -angle, -10, -0.0f, -0.0f},
            {2.5f, 2.5f, 10, 10, angle, 10, 1, 1}};
  }
  make_env(env_id);  // throws, listing the known ids
  throw std::logic_error("observation_box: no Box for " + std::string(env_id));
}

}  // namespace gladius
