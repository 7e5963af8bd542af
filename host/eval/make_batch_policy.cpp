// The policy spec parser of evaluation and collection, and the per-episode adapter that runs
// the reference policies of gladius/policies.hpp as a BatchPolicy.
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/policies.hpp"
#include "gladius/ppo.hpp"
#include "host/eval/ppo_batch_policy.hpp"

namespace gladius {
namespace {

// One gladius::Policy per slot, remade from the episode's seed at every episode start, so an
// episode's random choices do not depend on what its slot ran before.
class PerEpisodePolicy final : public BatchPolicy {
 public:
  PerEpisodePolicy(std::string spec, std::string env_id, int num_slots)
      : spec_(std::move(spec)),
        env_id_(std::move(env_id)),
        obs_dim_(make_env(env_id_)->observation_dim()),
        policies_(static_cast<std::size_t>(num_slots)) {
    make_policy(spec_, env_id_, 0);  // fail on a bad spec now, not at the first episode
  }

  int num_slots() const override { return static_cast<int>(policies_.size()); }

  void begin_episode(int slot, std::uint64_t seed) override {
    policies_.at(static_cast<std::size_t>(slot)) = make_policy(spec_, env_id_, seed);
  }

  void act(std::span<const float> observations, std::span<const std::uint8_t> active,
           std::span<int> actions) override {
    const auto dim = static_cast<std::size_t>(obs_dim_);
    for (std::size_t i = 0; i < policies_.size(); ++i) {
      if (active[i]) actions[i] = policies_[i]->act(observations.subspan(i * dim, dim));
    }
  }

  std::string name() const override { return spec_; }

 private:
  std::string spec_;
  std::string env_id_;
  int obs_dim_;
  std::vector<std::unique_ptr<Policy>> policies_;
};

}  // namespace

std::unique_ptr<BatchPolicy> make_batch_policy(std::string_view spec, std::string_view env_id,
                                               int num_slots, double random_action_prob) {
  const std::unique_ptr<Env> env = make_env(env_id);  // validates the id, naming the known ones
  if (num_slots < 1) {
    throw std::invalid_argument("batch policy: num_slots must be >= 1, got " +
                                std::to_string(num_slots));
  }
  if (spec == "greedy" || spec == "softmax") {
    throw std::invalid_argument("policy '" + std::string(spec) +
                                "' acts on a trained Q network: give a checkpoint (make_q_policy)");
  }
  constexpr std::string_view kPpoPrefix = "ppo:";
  if (spec.starts_with(kPpoPrefix)) {
    const std::string file(spec.substr(kPpoPrefix.size()));
    if (file.empty()) {
      throw std::invalid_argument(
          "policy 'ppo:' names no file; use ppo:FILE with a file written "
          "by 'gladius ppo'");
    }
    const PpoPolicyFile ppo = load_ppo_policy(file);
    if (ppo.env_id != env_id || ppo.policy_spec.input_dim != env->observation_dim() ||
        ppo.policy_spec.output_dim != env->num_actions()) {
      throw std::invalid_argument(file + ": PPO policy for " + ppo.env_id + " (obs dim " +
                                  std::to_string(ppo.policy_spec.input_dim) + ", " +
                                  std::to_string(ppo.policy_spec.output_dim) +
                                  " actions) cannot act in " + std::string(env_id) + " (obs dim " +
                                  std::to_string(env->observation_dim()) + ", " +
                                  std::to_string(env->num_actions()) + " actions)");
    }
    return eval::make_ppo_batch_policy(ppo, num_slots, random_action_prob);
  }
  if (spec == "random" || spec == "heuristic" || spec.starts_with("heuristic:")) {
    try {
      return std::make_unique<PerEpisodePolicy>(std::string(spec), std::string(env_id), num_slots);
    } catch (const std::invalid_argument&) {
      if (spec == "random" || spec == "heuristic") throw;  // a message about the env, keep it
    }
  }
  throw std::invalid_argument("unknown policy '" + std::string(spec) +
                              "'; expected greedy or softmax (with a checkpoint), random, "
                              "heuristic, heuristic:EPS with EPS in [0, 1], or ppo:FILE");
}

}  // namespace gladius
