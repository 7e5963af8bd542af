// Reference policies for the environments of gladius/envs.hpp: behaviour policies for data
// collection and baselines for evaluation.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "gladius/envs.hpp"

namespace gladius {

// Maps an observation to a discrete action. Stateless apart from its own random stream.
class Policy {
 public:
  virtual ~Policy() = default;
  virtual int act(std::span<const float> observation) = 0;
  virtual std::string name() const = 0;
};

// Uniform over [0, num_actions), from a Philox stream keyed by `seed`.
std::unique_ptr<Policy> make_random_policy(int num_actions, std::uint64_t seed);

// The hand-written controller for `env_id`:
//   CartPole-v1    push towards where the pole is heading: right iff theta + 0.5 theta_dot > 0
//                  (Gymnasium: 500 / 500 on seeds 0-19);
//   Acrobot-v1     energy pumping: torque in the sign of the second joint's velocity, so the
//                  motor's power torque * dtheta2 is never negative (Gymnasium: about -78);
//   LunarLander-v3 Gymnasium's heuristic() from lunar_lander.py (about 253 on seeds 0-99).
// Throws std::invalid_argument for other ids.
std::unique_ptr<Policy> make_heuristic_policy(std::string_view env_id);

// With probability epsilon a uniform random action, else `inner`'s (which is always asked, so
// its own state does not depend on the coin).
std::unique_ptr<Policy> make_epsilon_noisy_policy(std::unique_ptr<Policy> inner, double epsilon,
                                                  int num_actions, std::uint64_t seed);

// "random", "heuristic" or "heuristic:EPS" (EPS in [0, 1]) for `env_id`; throws
// std::invalid_argument naming the accepted forms otherwise.
std::unique_ptr<Policy> make_policy(std::string_view spec, std::string_view env_id,
                                    std::uint64_t seed);

struct EpisodeOutcome {
  double total_reward = 0;
  std::int64_t length = 0;
  bool terminated = false;
  bool truncated = false;
};

// Runs one episode of `policy` in `env` from reset(seed).
EpisodeOutcome run_episode(Env& env, Policy& policy, std::uint64_t seed);

}  // namespace gladius
