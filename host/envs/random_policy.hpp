// Uniform random actions: the random half of the paper's behaviour data and the baseline.
#pragma once

#include "gladius/policies.hpp"
#include "host/envs/env_rng.hpp"

namespace gladius::envs {

class RandomPolicy final : public Policy {
 public:
  RandomPolicy(int num_actions, std::uint64_t seed) : num_actions_(num_actions) { rng_.seed(seed); }
  int act(std::span<const float> /*observation*/) override { return rng_.below(num_actions_); }
  std::string name() const override { return "random"; }

 private:
  int num_actions_;
  EnvRng rng_{RngStream::kRandomPolicy};
};

}  // namespace gladius::envs
