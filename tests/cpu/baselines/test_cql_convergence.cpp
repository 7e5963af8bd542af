// Discrete CQL reaches its conservative fixed point on a small tabular MDP.
//
// Set-up: the 6-state, 3-action random MDP of the core convergence test (one-hot observations,
// linear Q, so Q is exactly tabular), gamma 0.8, deterministic rewards, alpha 0.2, a target
// update every 100 steps, uniform-random data from which every transition taking action 2 in
// an even state is removed: those (s, a) are not covered. With a tabular Q, the stationary
// point of Huber-TD + alpha (logsumexp Q(s) - Q(s, a_data)) satisfies, per covered (s, a),
//   mean_i clamp(Q(s, a) - y_i, -1, 1) = -alpha (pi_Q(a|s) / beta(a|s) - 1),
// y_i the Bellman targets of the data's transitions from (s, a); uncovered entries get only the
// conservative gradient alpha d(s) pi_Q(a|s) > 0, so they sink, the double-DQN argmax leaves
// them, and y_i = r_i + gamma m_i max_{a' covered in s'_i} Q(s'_i, a'). The reference is that
// fixed point, computed exactly (conservative_fixed_point). The Huber clamp matters: with
// stochastic transitions the y_i of one (s, a) spread over more than 1, and the mean-squared
// fixed point sits up to 0.3 higher here.
//
// Tolerances: covered entries within 0.1 of the reference (they end within 0.07: the rest is
// the noise of constant-step Adam at lr 1e-2, batch 1024) and below the optimal Q* of the true
// MDP; uncovered entries below Q* - 1 (they end near -5, Q* being 1.8 to 3.5 there). With
// alpha 0.2 the reference lies about 0.5 below the alpha = 0 fixed point, so a trainer that
// dropped the conservative term fails the first check.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/cql_trainer.hpp"
#include "gladius/tabular_mdp.hpp"

namespace gladius {
namespace {

constexpr int kStates = 6, kActions = 3;
constexpr double kGamma = 0.8, kAlpha = 0.2;

bool covered(int s, int a) {
  return !(s % 2 == 0 && a == 2);
}

int state_of(const float* one_hot_row) {
  return static_cast<int>(std::max_element(one_hot_row, one_hot_row + kStates) - one_hot_row);
}

Dataset drop_uncovered(const Dataset& full) {
  Dataset d;
  d.obs_dim = full.obs_dim;
  d.num_actions = full.num_actions;
  for (std::int64_t i = 0; i < full.size(); ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const float* o = full.obs.data() + k * kStates;
    if (!covered(state_of(o), full.action[k])) continue;
    d.obs.insert(d.obs.end(), o, o + kStates);
    d.next_obs.insert(d.next_obs.end(), full.next_obs.data() + k * kStates,
                      full.next_obs.data() + (k + 1) * kStates);
    d.action.push_back(full.action[k]);
    d.reward.push_back(full.reward[k]);
    d.terminated.push_back(full.terminated[k]);
    d.truncated.push_back(full.truncated[k]);
  }
  return d;
}

// The exact stationary point of the CQL loss with a tabular Q, over the data's transitions
// (see the top): for each covered (s, a), solve
//   mean_i clamp(Q(s,a) - y_i, -1, 1) = -alpha (pi(a|s) / beta(a|s) - 1)
// by bisection (the left side increases with Q), y_i = r_i + gamma m_i max_{a' covered in s'_i}
// Q(s'_i, a'), pi = softmax of Q(s, .) over the covered actions; sweep until it settles.
// Uncovered entries are left at 0 (their stationary value is -infinity).
std::vector<double> conservative_fixed_point(const Dataset& d) {
  struct Sample {
    int next_state;
    double reward, mask;
  };
  std::vector<std::vector<Sample>> samples(kStates * kActions);
  std::vector<double> state_count(kStates, 0.0);
  for (std::int64_t i = 0; i < d.size(); ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const int s = state_of(d.obs.data() + k * kStates);
    samples[static_cast<std::size_t>(s * kActions + d.action[k])].push_back(
        Sample{state_of(d.next_obs.data() + k * kStates), static_cast<double>(d.reward[k]),
               d.terminated[k] != 0 ? 0.0 : 1.0});
    state_count[static_cast<std::size_t>(s)] += 1.0;
  }
  std::vector<double> q(kStates * kActions, 0.0);
  for (int sweep = 0; sweep < 300; ++sweep) {
    std::vector<double> v(kStates, -1e300);
    for (int s = 0; s < kStates; ++s)
      for (int a = 0; a < kActions; ++a)
        if (covered(s, a))
          v[static_cast<std::size_t>(s)] = std::max(v[static_cast<std::size_t>(s)],
                                                    q[static_cast<std::size_t>(s * kActions + a)]);
    std::vector<double> next = q;
    for (int s = 0; s < kStates; ++s) {
      double z = 0;
      for (int a = 0; a < kActions; ++a)
        if (covered(s, a)) z += std::exp(q[static_cast<std::size_t>(s * kActions + a)]);
      for (int a = 0; a < kActions; ++a) {
        if (!covered(s, a)) continue;
        const std::size_t e = static_cast<std::size_t>(s * kActions + a);
        const auto& list = samples[e];
        const double beta =
            static_cast<double>(list.size()) / state_count[static_cast<std::size_t>(s)];
        const double rhs = -kAlpha * (std::exp(q[e]) / z / beta - 1.0);
        double lo = -50, hi = 50;
        for (int step = 0; step < 60; ++step) {
          const double mid = 0.5 * (lo + hi);
          double lhs = 0;
          for (const Sample& x : list) {
            const double y = x.reward + kGamma * x.mask * v[static_cast<std::size_t>(x.next_state)];
            lhs += std::clamp(mid - y, -1.0, 1.0);
          }
          (lhs / static_cast<double>(list.size()) < rhs ? lo : hi) = mid;
        }
        next[e] = 0.5 * (lo + hi);
      }
    }
    q = next;
  }
  return q;
}

// Optimal (hard-max) Q of the true MDP by value iteration.
std::vector<double> optimal_q(const TabularMdp& mdp) {
  std::vector<double> q(kStates * kActions, 0.0);
  for (int sweep = 0; sweep < 400; ++sweep) {
    std::vector<double> v(kStates);
    for (int s = 0; s < kStates; ++s)
      v[static_cast<std::size_t>(s)] =
          *std::max_element(q.begin() + s * kActions, q.begin() + (s + 1) * kActions);
    for (int s = 0; s < kStates; ++s) {
      for (int a = 0; a < kActions; ++a) {
        const std::size_t e = static_cast<std::size_t>(s * kActions + a);
        double expected = 0;
        for (int s2 = 0; s2 < kStates; ++s2)
          expected += mdp.transition[e * kStates + static_cast<std::size_t>(s2)] *
                      v[static_cast<std::size_t>(s2)];
        q[e] = mdp.reward[e] + kGamma * (1.0 - mdp.termination[e]) * expected;
      }
    }
  }
  return q;
}

TEST(CqlConvergence, TabularMdpReachesAConservativeFixedPoint) {
  const TabularMdp mdp = TabularMdp::random(kStates, kActions, 2024, 0.1, 0.0);
  const Dataset full = flatten_episodes(sample_tabular_episodes(mdp, 800, 8, 7), kStates, kActions);
  const Dataset data = drop_uncovered(full);
  ASSERT_GT(data.size(), 2500);
  const std::vector<double> q_b = conservative_fixed_point(data);
  const std::vector<double> q_star = optimal_q(mdp);

  CqlConfig config;
  config.common.gamma = static_cast<float>(kGamma);
  config.common.hidden = {};
  config.common.batch = 1024;
  config.common.replicas = {ReplicaConfig{1, 1e-2f, 1e-3f, 1.0f}};
  config.alpha = static_cast<float>(kAlpha);
  config.target_update_every = 100;
  auto backend = make_cpu_backend();
  CqlTrainer trainer(*backend, data, config);
  trainer.train(6000);
  const TrainingMetrics metrics = trainer.read_metrics();
  EXPECT_TRUE(std::isfinite(metrics.descent_loss[0]));
  EXPECT_GT(metrics.ascent_loss[0], 0.0);  // the conservative term is a logsumexp gap

  std::vector<float> obs;
  for (int s = 0; s < kStates; ++s) {
    const auto o = one_hot(s, kStates);
    obs.insert(obs.end(), o.begin(), o.end());
  }
  const std::vector<float> q = trainer.evaluate_q(0, obs, kStates);
  const double tolerance = 0.1;
  double worst_covered = 0;
  for (int s = 0; s < kStates; ++s) {
    for (int a = 0; a < kActions; ++a) {
      const std::size_t e = static_cast<std::size_t>(s * kActions + a);
      ASSERT_TRUE(std::isfinite(q[e]));
      if (covered(s, a)) {
        worst_covered = std::max(worst_covered, std::abs(q[e] - q_b[e]));
        EXPECT_LT(q[e], q_star[e]) << "covered (" << s << ", " << a << ")";
      } else {
        EXPECT_LT(q[e], q_star[e] - 1.0) << "uncovered (" << s << ", " << a << ")";
      }
    }
  }
  RecordProperty("worst_covered_error", std::to_string(worst_covered));
  EXPECT_LT(worst_covered, tolerance);
}

}  // namespace
}  // namespace gladius
