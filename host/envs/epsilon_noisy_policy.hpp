// An epsilon-noisy wrapper: the paper's behaviour data mixes random actions into a policy.
#pragma once

#include <memory>
#include <utility>

#include "gladius/policies.hpp"
#include "host/envs/env_rng.hpp"

namespace gladius::envs {

class EpsilonNoisyPolicy final : public Policy {
 public:
  EpsilonNoisyPolicy(std::unique_ptr<Policy> inner, double epsilon, int num_actions,
                     std::uint64_t seed)
      : inner_(std::move(inner)), epsilon_(epsilon), num_actions_(num_actions) {
    rng_.seed(seed);
  }

  int act(std::span<const float> observation) override {
    const int chosen = inner_->act(observation);
    // Coin and random action are both drawn every step, so the stream's position does not
    // depend on the coin's outcome.
    const bool explore = rng_.uniform01() < epsilon_;
    const int random_action = rng_.below(num_actions_);
    return explore ? random_action : chosen;
  }
  std::string name() const override;

 private:
  std::unique_ptr<Policy> inner_;
  double epsilon_;
  int num_actions_;
  EnvRng rng_{RngStream::kExploration};
};

}  // namespace gladius::envs
