// Gymnasium's observation_space of each environment: what the environment itself declares.
#include "gladius/observation_space.hpp"

#include "gladius/envs.hpp"

namespace gladius {

ObservationBox observation_box(std::string_view env_id) {
  const auto env = make_env(env_id);  // an unknown id throws, listing the known ones
  return {env->observation_low(), env->observation_high()};
}

}  // namespace gladius
