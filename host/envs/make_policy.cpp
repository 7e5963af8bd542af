// Policy factories, the "random" / "heuristic[:EPS]" spec parser, and one-episode rollouts.
#include <charconv>
#include <stdexcept>
#include <string>

#include "gladius/policies.hpp"
#include "host/envs/acrobot_controller.hpp"
#include "host/envs/cart_pole_controller.hpp"
#include "host/envs/epsilon_noisy_policy.hpp"
#include "host/envs/lunar_lander_heuristic.hpp"
#include "host/envs/random_policy.hpp"

namespace gladius {

std::string envs::EpsilonNoisyPolicy::name() const {
  return inner_->name() + ":" + std::to_string(epsilon_);
}

std::unique_ptr<Policy> make_random_policy(int num_actions, std::uint64_t seed) {
  if (num_actions < 1) {
    throw std::invalid_argument("random policy: num_actions must be >= 1, got " +
                                std::to_string(num_actions));
  }
  return std::make_unique<envs::RandomPolicy>(num_actions, seed);
}

std::unique_ptr<Policy> make_heuristic_policy(std::string_view env_id) {
  if (env_id == "CartPole-v1") return std::make_unique<envs::CartPoleController>();
  if (env_id == "Acrobot-v1") return std::make_unique<envs::AcrobotController>();
  if (env_id == "LunarLander-v3") return std::make_unique<envs::LunarLanderHeuristic>();
  throw std::invalid_argument("no heuristic policy for environment '" + std::string(env_id) +
                              "'; known: CartPole-v1, Acrobot-v1, LunarLander-v3");
}

std::unique_ptr<Policy> make_epsilon_noisy_policy(std::unique_ptr<Policy> inner, double epsilon,
                                                  int num_actions, std::uint64_t seed) {
  if (!(epsilon >= 0.0 && epsilon <= 1.0)) {
    throw std::invalid_argument("epsilon-noisy policy: epsilon must be in [0, 1], got " +
                                std::to_string(epsilon));
  }
  if (num_actions < 1) {
    throw std::invalid_argument("epsilon-noisy policy: num_actions must be >= 1, got " +
                                std::to_string(num_actions));
  }
  return std::make_unique<envs::EpsilonNoisyPolicy>(std::move(inner), epsilon, num_actions, seed);
}

std::unique_ptr<Policy> make_policy(std::string_view spec, std::string_view env_id,
                                    std::uint64_t seed) {
  const int num_actions = make_env(env_id)->num_actions();  // also validates env_id
  if (spec == "random") return make_random_policy(num_actions, seed);
  if (spec == "heuristic") return make_heuristic_policy(env_id);
  constexpr std::string_view kNoisyPrefix = "heuristic:";
  if (spec.starts_with(kNoisyPrefix)) {
    const std::string_view number = spec.substr(kNoisyPrefix.size());
    double epsilon = 0;
    const auto [end, error] =
        std::from_chars(number.data(), number.data() + number.size(), epsilon);
    if (error == std::errc() && end == number.data() + number.size() && epsilon >= 0.0 &&
        epsilon <= 1.0) {
      return make_epsilon_noisy_policy(make_heuristic_policy(env_id), epsilon, num_actions, seed);
    }
  }
  throw std::invalid_argument("unknown policy '" + std::string(spec) +
                              "'; expected 'random', 'heuristic' or 'heuristic:EPS' with EPS "
                              "in [0, 1] (e.g. 'heuristic:0.3')");
}

EpisodeOutcome run_episode(Env& env, Policy& policy, std::uint64_t seed) {
  EpisodeOutcome outcome;
  std::vector<float> obs = env.reset(seed);
  while (!env.episode_over()) {
    StepResult r = env.step(policy.act(obs));
    outcome.total_reward += r.reward;
    ++outcome.length;
    outcome.terminated = r.terminated;
    outcome.truncated = r.truncated;
    obs = std::move(r.observation);
  }
  return outcome;
}

}  // namespace gladius
