#include "host/eval/ppo_batch_policy.hpp"

#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/soft_bellman.hpp"
#include "host/eval/host_mlp.hpp"
#include "host/eval/policy_rng.hpp"

namespace gladius::eval {
namespace {

class PpoBatchPolicy final : public BatchPolicy {
 public:
  PpoBatchPolicy(const PpoPolicyFile& file, int num_slots, double random_action_prob)
      : actor_(file.policy_spec, file.policy_params),
        random_action_prob_(random_action_prob),
        slots_(num_slots),
        seeds_(static_cast<std::size_t>(num_slots), 0),
        steps_(static_cast<std::size_t>(num_slots), 0) {
    if (num_slots < 1) throw std::invalid_argument("PPO policy: num_slots must be >= 1");
    if (!(random_action_prob >= 0.0 && random_action_prob <= 1.0)) {
      throw std::invalid_argument(
          "PPO policy: the random-action probability must be in [0, 1], "
          "got " +
          std::to_string(random_action_prob));
    }
    const auto rows = static_cast<std::size_t>(num_slots);
    input_.resize(rows * static_cast<std::size_t>(file.policy_spec.input_dim));
    logits_.resize(rows * static_cast<std::size_t>(file.policy_spec.output_dim));
    pi_.resize(static_cast<std::size_t>(file.policy_spec.output_dim));
  }

  int num_slots() const override { return slots_; }

  void begin_episode(int slot, std::uint64_t seed) override {
    seeds_.at(static_cast<std::size_t>(slot)) = seed;
    steps_.at(static_cast<std::size_t>(slot)) = 0;
  }

  void act(std::span<const float> observations, std::span<const std::uint8_t> active,
           std::span<int> actions) override {
    const auto dim = static_cast<std::size_t>(actor_.layout().spec().input_dim);
    const int num_actions = actor_.output_dim();
    rows_.clear();
    for (std::size_t i = 0; i < static_cast<std::size_t>(slots_); ++i) {
      if (!active[i]) continue;
      std::copy_n(observations.begin() + static_cast<std::ptrdiff_t>(i * dim), dim,
                  input_.begin() + static_cast<std::ptrdiff_t>(rows_.size() * dim));
      rows_.push_back(i);
    }
    if (rows_.empty()) return;
    actor_.forward(input_.data(), static_cast<int>(rows_.size()), logits_.data());
    for (std::size_t j = 0; j < rows_.size(); ++j) {
      const std::size_t slot = rows_[j];
      // Every draw is made every step, so the stream does not depend on the coin.
      const Philox4x32 bits = policy_draw(seeds_[slot], PolicyStream::kPpoAction, steps_[slot]++);
      soft_policy(logits_.data() + j * static_cast<std::size_t>(num_actions), num_actions, 1.0f,
                  pi_.data());
      const int sampled = sample_categorical(pi_.data(), num_actions, unit_interval(bits.v[0]));
      const bool explore = unit_interval(bits.v[1]) < random_action_prob_;
      const int random_action =
          static_cast<int>(uniform_below(bits.v[2], static_cast<std::uint32_t>(num_actions)));
      actions[slot] = explore ? random_action : sampled;
    }
  }

  std::string name() const override {
    return random_action_prob_ > 0
               ? "ppo (random actions " + std::to_string(random_action_prob_) + ")"
               : "ppo";
  }

 private:
  HostMlp actor_;
  double random_action_prob_;
  int slots_;
  std::vector<std::uint64_t> seeds_;
  std::vector<std::uint64_t> steps_;
  std::vector<float> input_, logits_, pi_;
  std::vector<std::size_t> rows_;
};

}  // namespace

std::unique_ptr<BatchPolicy> make_ppo_batch_policy(const PpoPolicyFile& file, int num_slots,
                                                   double random_action_prob) {
  return std::make_unique<PpoBatchPolicy>(file, num_slots, random_action_prob);
}

}  // namespace gladius::eval
