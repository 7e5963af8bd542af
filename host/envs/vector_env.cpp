#include <algorithm>
#include <stdexcept>
#include <string>

#include "gladius/envs.hpp"

namespace gladius {

VectorEnv::VectorEnv(std::string_view id, int num_envs, bool auto_reset)
    : id_(id), auto_reset_(auto_reset) {
  if (num_envs < 1) {
    throw std::invalid_argument("VectorEnv(" + id_ + "): num_envs must be >= 1, got " +
                                std::to_string(num_envs));
  }
  for (int i = 0; i < num_envs; ++i) envs_.push_back(make_env(id));
  observation_dim_ = envs_.front()->observation_dim();
  num_actions_ = envs_.front()->num_actions();
  const auto n = static_cast<std::size_t>(num_envs);
  const auto rows = n * static_cast<std::size_t>(observation_dim_);
  batch_.observations.assign(rows, 0.0f);
  batch_.rewards.assign(n, 0.0);
  batch_.terminated.assign(n, 0);
  batch_.truncated.assign(n, 0);
  final_observations_.assign(rows, 0.0f);
}

std::vector<float> VectorEnv::reset(std::uint64_t seed) {
  const auto dim = static_cast<std::size_t>(observation_dim_);
  for (std::size_t i = 0; i < envs_.size(); ++i) {
    const std::vector<float> obs = envs_[i]->reset(seed + i);
    std::copy(obs.begin(), obs.end(), batch_.observations.begin() + i * dim);
    batch_.rewards[i] = 0.0;
    batch_.terminated[i] = 0;
    batch_.truncated[i] = 0;
  }
  return batch_.observations;
}

const VectorEnv::Batch& VectorEnv::step(std::span<const int> actions) {
  if (actions.size() != envs_.size()) {
    throw std::invalid_argument("VectorEnv(" + id_ + ")::step: got " +
                                std::to_string(actions.size()) + " actions for " +
                                std::to_string(envs_.size()) + " environments");
  }
  const auto dim = static_cast<std::size_t>(observation_dim_);
  for (std::size_t i = 0; i < envs_.size(); ++i) {
    Env& env = *envs_[i];
    if (env.episode_over()) {  // only reachable with auto-reset off: frozen copy
      batch_.rewards[i] = 0.0;
      continue;
    }
    const StepResult r = env.step(actions[i]);
    batch_.rewards[i] = r.reward;
    batch_.terminated[i] = r.terminated ? 1 : 0;
    batch_.truncated[i] = r.truncated ? 1 : 0;
    auto row = batch_.observations.begin() + static_cast<std::ptrdiff_t>(i * dim);
    if (auto_reset_ && env.episode_over()) {
      std::copy(r.observation.begin(), r.observation.end(),
                final_observations_.begin() + static_cast<std::ptrdiff_t>(i * dim));
      const std::vector<float> first = env.reset();
      std::copy(first.begin(), first.end(), row);
    } else {
      std::copy(r.observation.begin(), r.observation.end(), row);
    }
  }
  return batch_;
}

bool VectorEnv::episode_over(int i) const {
  return envs_.at(i)->episode_over();
}

bool VectorEnv::all_episodes_over() const {
  return std::all_of(envs_.begin(), envs_.end(), [](const auto& e) { return e->episode_over(); });
}

}  // namespace gladius
