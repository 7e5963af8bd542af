// The behaviour filter (a replica's support_filter, docs/DESIGN.md section 12.6): the admitted
// actions and the filtered policies against their definition on fresh random rows, Q and xi
// training unchanged by it, the behaviour network learning the data's actions and the filtered
// policy then keeping to them, the network surviving a save and restore, and the settings
// checked, recorded and refused where they do not apply.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/cql_config.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/support_filter.hpp"
#include "host/core/config_json.hpp"
#include "host/core/trainer_support.hpp"
#include "tests/cpu/core/trained_parameters.hpp"

namespace gladius {
namespace {

using ::testing::HasSubstr;

// The admitted set straight from its definition: pi_b(b) >= tau * max pi_b, in double.
std::vector<bool> admitted_by_definition(const std::vector<float>& logits, float tau) {
  std::vector<double> p(logits.size());
  const double top = *std::max_element(logits.begin(), logits.end());
  double sum = 0;
  for (std::size_t b = 0; b < p.size(); ++b) sum += p[b] = std::exp(logits[b] - top);
  double best = 0;
  for (double& v : p) best = std::max(best, v /= sum);
  std::vector<bool> in(p.size());
  for (std::size_t b = 0; b < p.size(); ++b) in[b] = p[b] >= double(tau) * best;
  return in;
}

TEST(SupportFilter, GreedyAndSoftPoliciesKeepToTheAdmittedActions) {
  std::mt19937 rng(20261217);
  std::normal_distribution<float> normal(0.0f, 2.0f);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  for (int trial = 0; trial < 500; ++trial) {
    const int n = 1 + trial % 7;
    const float tau = trial % 5 == 0 ? 0.0f : unit(rng);
    std::vector<float> q(n), logits(n), pi(n);
    for (int b = 0; b < n; ++b) {
      q[b] = normal(rng);
      logits[b] = normal(rng) * (trial % 3 == 0 ? 40.0f : 1.0f);
    }
    const std::vector<bool> in = admitted_by_definition(logits, tau);
    int expected = -1;
    for (int b = 0; b < n; ++b) {
      if (in[b] && (expected < 0 || q[b] > q[expected])) expected = b;
    }
    ASSERT_GE(expected, 0);
    EXPECT_EQ(filtered_greedy_action(q.data(), logits.data(), n, tau), expected) << trial;

    const float lambda = 0.1f + unit(rng);
    filtered_soft_policy(q.data(), logits.data(), n, lambda, tau, pi.data());
    double sum = 0;
    for (int b = 0; b < n; ++b) {
      sum += pi[b];
      if (!in[b]) {
        EXPECT_EQ(pi[b], 0.0f) << trial;
      } else {
        // Among admitted actions the ratio is softmax(Q / lambda)'s.
        EXPECT_NEAR(std::log(pi[b] / pi[expected]), (q[b] - q[expected]) / lambda, 1e-3) << trial;
      }
    }
    EXPECT_NEAR(sum, 1.0, 1e-5) << trial;
  }
  // tau 0 is the plain argmax; tau 1 keeps only the most likely actions.
  const std::vector<float> q = {3, 1, 2}, logits = {0, 5, 5};
  EXPECT_EQ(filtered_greedy_action(q.data(), logits.data(), 3, 0.0f), 0);
  EXPECT_EQ(filtered_greedy_action(q.data(), logits.data(), 3, 1.0f), 2);
}

// Four states (one-hot), three actions; the data takes action s % 3 in state s, so a fitted
// behaviour network admits that action alone at a high tau.
Dataset deterministic_behaviour_dataset() {
  Dataset d;
  d.obs_dim = 4;
  d.num_actions = 3;
  for (int i = 0; i < 400; ++i) {
    const int s = i % 4, next = (i + 1) % 4;
    for (int k = 0; k < 4; ++k) {
      d.obs.push_back(k == s ? 1.0f : 0.0f);
      d.next_obs.push_back(k == next ? 1.0f : 0.0f);
    }
    d.action.push_back(s % 3);
    d.reward.push_back(s == 2 ? 1.0f : 0.0f);
    d.terminated.push_back(0);
    d.truncated.push_back(0);
  }
  return d;
}

OffGladiusConfig filter_config(float tau) {
  OffGladiusConfig c;
  c.hidden = {16};
  c.batch = 64;
  c.xi_steps = 2;
  ReplicaConfig plain{5, 1e-2f, 3e-2f, 0.5f};
  ReplicaConfig filtered = plain;
  filtered.support_filter = tau;
  c.replicas = {plain, filtered};
  return c;
}

TEST(SupportFilter, QAndXiTrainExactlyAsWithoutIt) {
  const Dataset data = deterministic_behaviour_dataset();
  auto backend = make_cpu_backend(1);
  // Replica 1 filters, replica 0 (the same seed) does not: their Q and xi must stay bit-equal.
  OffGladiusTrainer trainer(*backend, data, filter_config(0.5f));
  ASSERT_EQ(trainer.networks().back()->name, "behavior");
  trainer.train(30);
  EXPECT_EQ(test::replica_params(*backend, trainer, "q", 0),
            test::replica_params(*backend, trainer, "q", 1));
  EXPECT_EQ(test::replica_params(*backend, trainer, "xi", 0),
            test::replica_params(*backend, trainer, "xi", 1));

  // And the same as a run in which nobody filters (which then has no behaviour network).
  OffGladiusConfig none = filter_config(0.0f);
  OffGladiusTrainer plain(*backend, data, none);
  ASSERT_EQ(plain.networks().size(), 2u);
  plain.train(30);
  EXPECT_EQ(test::replica_params(*backend, plain, "q", 1),
            test::replica_params(*backend, trainer, "q", 1));
  EXPECT_EQ(test::replica_params(*backend, plain, "xi", 1),
            test::replica_params(*backend, trainer, "xi", 1));
}

TEST(SupportFilter, TheFilteredPolicyTakesTheDataActions) {
  const Dataset data = deterministic_behaviour_dataset();
  auto backend = make_cpu_backend(1);
  OffGladiusConfig config = filter_config(0.9f);
  config.replicas = {config.replicas[1]};
  OffGladiusTrainer trainer(*backend, data, config);
  trainer.train(400);
  const Network& behavior = trainer.network("behavior");
  const std::vector<float> params =
      download(backend.operator*(), behavior.params.data(), behavior.total());
  // On each state, the behaviour network's most likely action is the data's.
  std::vector<float> obs(16, 0.0f);
  for (int s = 0; s < 4; ++s) obs[s * 4 + s] = 1.0f;
  const std::vector<float> logits =
      evaluate_mlp(*backend, behavior.layout, behavior.params.data(), obs, 4);
  const std::vector<float> q = trainer.evaluate_q(0, obs, 4);
  for (int s = 0; s < 4; ++s) {
    const float* z = logits.data() + s * 3;
    EXPECT_EQ(std::max_element(z, z + 3) - z, s % 3) << "state " << s;
  }
  // A 4-slot greedy policy over the same states acts with the data's action everywhere at
  // tau 0.9, whatever Q prefers.
  const SupportFilter filter{behavior.layout.spec(), params, {0.9f}};
  auto policy = make_q_policy(*backend, trainer.q_layout(), trainer.q_params(),
                              QPolicyKind::kGreedy, 0.5f, 4, &filter);
  std::vector<std::uint8_t> active(4, 1);
  std::vector<int> actions(4, -1);
  policy->act(obs, active, actions);
  for (int s = 0; s < 4; ++s) {
    EXPECT_EQ(actions[s], s % 3) << "state " << s;
    EXPECT_EQ(actions[s], filtered_greedy_action(q.data() + s * 3, logits.data() + s * 3, 3, 0.9f));
  }
  EXPECT_THAT(policy->name(), HasSubstr("within the data's actions"));
}

TEST(SupportFilter, TheBehaviourNetworkSurvivesASaveAndRestore) {
  const Dataset data = deterministic_behaviour_dataset();
  auto backend = make_cpu_backend(1);
  const OffGladiusConfig config = filter_config(0.3f);
  OffGladiusTrainer first(*backend, data, config);
  first.train(7);
  const TrainerState saved = first.save_state();
  ASSERT_NE(saved.find_network("behavior"), nullptr);
  first.train(9);
  OffGladiusTrainer second(*backend, data, config);
  second.restore_state(saved);
  second.train(9);
  for (const char* name : {"q", "xi", "behavior"}) {
    for (int r = 0; r < 2; ++r) {
      EXPECT_EQ(test::replica_params(*backend, first, name, r),
                test::replica_params(*backend, second, name, r))
          << name << " replica " << r;
    }
  }
}

TEST(SupportFilter, SettingsAreCheckedRecordedAndRefusedElsewhere) {
  OffGladiusConfig c = filter_config(0.3f);
  EXPECT_NO_THROW(c.validate());
  for (float bad : {-0.1f, 1.5f, std::nanf("")}) {
    c.replicas[1].support_filter = bad;
    try {
      c.validate();
      ADD_FAILURE() << "support_filter " << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("replica[1].support_filter"));
    }
  }
  c.replicas[1].support_filter = 0.25f;
  const TrainerConfig back = trainer_config_from_json(trainer_config_to_json(c));
  EXPECT_EQ(back.replicas[1].support_filter, 0.25f);
  EXPECT_EQ(back.replicas[0].support_filter, 0.0f);

  CqlConfig cql;
  cql.common.replicas[0].support_filter = 0.3f;
  try {
    cql.validate();
    ADD_FAILURE() << "CQL accepted support_filter";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("support_filter"));
  }
}

}  // namespace
}  // namespace gladius
