// Per-environment defaults of each algorithm, shared by `gladius train` and `gladius sweep` so
// that a sweep run and a single run of the same settings start from the same values.
#pragma once

#include <string>

#include "gladius/off_gladius_config.hpp"

namespace gladius {

// True for the environments with published defaults: CartPole-v1, Acrobot-v1, LunarLander-v3.
bool is_paper_env(const std::string& env_id);

// The settings shared by all trainers for `algo` ("off-gladius", "cql" or "optidice") on
// `env_id`: the paper's (or the baseline's) defaults for a paper environment, else the library
// defaults. Throws std::invalid_argument for an unknown algo.
OffGladiusConfig algo_common_defaults(const std::string& algo, const std::string& env_id);

}  // namespace gladius
