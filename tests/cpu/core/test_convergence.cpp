// Off-GLADIUS reaches the soft-optimal Q* on a small random tabular MDP.
//
// Set-up: 6 states, 3 actions, one-hot observations and a linear Q and xi (so both are exactly
// tabular), gamma 0.8, lambda 1, deterministic rewards; data from the uniform random policy
// covers every (s, a) pair, with terminations and time-limit truncations mixed in. The
// empirical objective's minimiser is the soft-optimal Q* of the maximum-likelihood MDP of the
// dataset: per (s, a), the TD term minus the debias term is the squared Bellman residual of the
// counted model plus Var(r) + 2 gamma Cov(r, m V'), and with deterministic rewards the last two
// do not depend on Q. So that Q* - from soft value iteration on the counted model - is the
// exact target.
//
// Tolerance: max |Q - Q*| <= 0.1 over all 18 entries, about 2% of the spread of Q* here. What
// is left is stochastic-gradient noise (batch 1024), almost all along the slowest direction of
// the problem - a common shift of every Q(s, a), whose curvature is (1 - gamma)^2 times that of
// a single entry - and it shrinks with the inverse-time step size. MDP seeds 1-5 and 2024 end
// between 0.02 and 0.05. A biased gradient does not get there: dropping the V(s') part of the
// residual gradient leaves 0.48, and masking truncations like terminations leaves 1.7 (short
// episodes, so that about one transition in nine is a truncation).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/tabular_mdp.hpp"

namespace gladius {
namespace {

constexpr int kStates = 6, kActions = 3;
constexpr double kGamma = 0.8, kLambda = 1.0;

struct TabularProblem {
  Dataset data;
  std::vector<double> q_star;
};

TabularProblem make_problem() {
  const TabularMdp mdp = TabularMdp::random(kStates, kActions, 2024, 0.1, 0.0);
  const auto episodes = sample_tabular_episodes(mdp, 800, 8, 7);
  TabularProblem p;
  p.data = flatten_episodes(episodes, kStates, kActions);
  const TabularMdp empirical = TabularMdp::empirical(p.data, kStates, kActions);
  p.q_star = soft_value_iteration(empirical, kGamma, kLambda);
  return p;
}

OffGladiusConfig tabular_config() {
  OffGladiusConfig c;
  c.gamma = static_cast<float>(kGamma);
  c.hidden = {};
  c.batch = 1024;
  c.xi_steps = 5;
  c.schedule = StepSchedule::kInverseTime;
  c.schedule_c2 = 250.0f;
  c.replicas = {ReplicaConfig{1, 5.0f, 10.0f, static_cast<float>(kLambda)}};
  return c;
}

double max_error(const OffGladiusTrainer& trainer, const std::vector<double>& q_star) {
  std::vector<float> obs;
  for (int s = 0; s < kStates; ++s) {
    const auto o = one_hot(s, kStates);
    obs.insert(obs.end(), o.begin(), o.end());
  }
  const std::vector<float> q = trainer.evaluate_q(0, obs, kStates);
  double worst = 0;
  for (std::size_t k = 0; k < q.size(); ++k) {
    EXPECT_TRUE(std::isfinite(q[k]));
    worst = std::max(worst, std::abs(static_cast<double>(q[k]) - q_star[k]));
  }
  return worst;
}

TEST(Convergence, TabularMdpReachesSoftOptimalQ) {
  const TabularProblem p = make_problem();
  ASSERT_GT(p.data.size(), 3000);
  auto backend = make_cpu_backend();
  OffGladiusTrainer trainer(*backend, p.data, tabular_config());
  const double initial = max_error(trainer, p.q_star);
  trainer.train(6000);
  const double final_error = max_error(trainer, p.q_star);
  RecordProperty("initial_max_error", std::to_string(initial));
  RecordProperty("final_max_error", std::to_string(final_error));
  EXPECT_GT(initial, 1.0);
  EXPECT_LT(final_error, 0.1) << "initial max |Q - Q*| was " << initial;
}

}  // namespace
}  // namespace gladius
