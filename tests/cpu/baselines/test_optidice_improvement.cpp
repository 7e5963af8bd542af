// OptiDICE's extracted policy improves on the behaviour policy of its data, on a small random
// tabular MDP (one-hot observations, linear networks, so every network is exactly tabular).
//
// The data comes from the uniform-random policy; the greedy policy (argmax of the weighted-BC
// logits) and the behaviour policy are both evaluated exactly on the true MDP (policy
// evaluation to convergence), averaged over uniform start states, with the data's gamma 0.8.
// The check: the greedy policy's value exceeds the behaviour's by at least half of the gap
// between the behaviour and the optimal policy. It ends far past that (about 3.41 against a
// behaviour value of 0.53 and an optimum of 3.48); behaviour cloning alone, which w = 1 would
// give, learns the uniform policy back and fails.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/optidice_trainer.hpp"
#include "gladius/tabular_mdp.hpp"

namespace gladius {
namespace {

constexpr int kStates = 6, kActions = 3;
constexpr double kGamma = 0.8;

// Mean over uniform start states of the value of the stochastic policy pi (states x actions).
double policy_value(const TabularMdp& mdp, const std::vector<double>& pi) {
  std::vector<double> v(kStates, 0.0);
  for (int sweep = 0; sweep < 500; ++sweep) {
    std::vector<double> next(kStates, 0.0);
    for (int s = 0; s < kStates; ++s) {
      for (int a = 0; a < kActions; ++a) {
        const std::size_t e = static_cast<std::size_t>(s * kActions + a);
        double expected = 0;
        for (int s2 = 0; s2 < kStates; ++s2)
          expected += mdp.transition[e * kStates + static_cast<std::size_t>(s2)] *
                      v[static_cast<std::size_t>(s2)];
        next[static_cast<std::size_t>(s)] +=
            pi[e] * (mdp.reward[e] + kGamma * (1.0 - mdp.termination[e]) * expected);
      }
    }
    v = next;
  }
  double total = 0;
  for (double x : v) total += x;
  return total / kStates;
}

// The optimal value by value iteration, for the size of the possible improvement.
double optimal_value(const TabularMdp& mdp) {
  std::vector<double> v(kStates, 0.0);
  for (int sweep = 0; sweep < 500; ++sweep) {
    std::vector<double> next(kStates, -1e300);
    for (int s = 0; s < kStates; ++s) {
      for (int a = 0; a < kActions; ++a) {
        const std::size_t e = static_cast<std::size_t>(s * kActions + a);
        double expected = 0;
        for (int s2 = 0; s2 < kStates; ++s2)
          expected += mdp.transition[e * kStates + static_cast<std::size_t>(s2)] *
                      v[static_cast<std::size_t>(s2)];
        next[static_cast<std::size_t>(s)] =
            std::max(next[static_cast<std::size_t>(s)],
                     mdp.reward[e] + kGamma * (1.0 - mdp.termination[e]) * expected);
      }
    }
    v = next;
  }
  double total = 0;
  for (double x : v) total += x;
  return total / kStates;
}

TEST(OptiDiceImprovement, GreedyPolicyBeatsTheBehaviourPolicy) {
  const TabularMdp mdp = TabularMdp::random(kStates, kActions, 2024, 0.1, 0.0);
  const Dataset data = flatten_episodes(sample_tabular_episodes(mdp, 800, 8, 7), kStates, kActions);

  OptiDiceConfig config;
  config.common.gamma = static_cast<float>(kGamma);
  config.common.hidden = {};
  config.common.batch = 1024;
  config.common.replicas = {ReplicaConfig{1, 1e-2f, 1e-2f, 1.0f}};
  config.alpha = 1.0f;
  auto backend = make_cpu_backend();
  OptiDiceTrainer trainer(*backend, data, config);
  trainer.train(3000);
  const TrainingMetrics metrics = trainer.read_metrics();
  ASSERT_TRUE(std::isfinite(metrics.descent_loss[0]));
  ASSERT_TRUE(std::isfinite(metrics.ascent_loss[0]));

  std::vector<float> obs;
  for (int s = 0; s < kStates; ++s) {
    const auto o = one_hot(s, kStates);
    obs.insert(obs.end(), o.begin(), o.end());
  }
  const std::vector<float> logits = trainer.evaluate_q(0, obs, kStates);
  std::vector<double> greedy(kStates * kActions, 0.0), uniform(kStates * kActions, 1.0 / kActions);
  for (int s = 0; s < kStates; ++s) {
    const auto row = logits.begin() + s * kActions;
    const auto best = std::max_element(row, row + kActions) - row;
    greedy[static_cast<std::size_t>(s * kActions + best)] = 1.0;
  }
  const double behaviour = policy_value(mdp, uniform);
  const double learned = policy_value(mdp, greedy);
  const double optimum = optimal_value(mdp);
  RecordProperty("behaviour_value", std::to_string(behaviour));
  RecordProperty("greedy_value", std::to_string(learned));
  RecordProperty("optimal_value", std::to_string(optimum));
  ASSERT_GT(optimum - behaviour, 0.5);  // room to improve
  EXPECT_GT(learned, behaviour + 0.5 * (optimum - behaviour))
      << "behaviour " << behaviour << " greedy " << learned << " optimal " << optimum;
}

}  // namespace
}  // namespace gladius
