// Evaluation: determinism per seed, independence from the batching, the statistics, and the
// policies of a Q network (greedy picks the argmax, softmax samples pi^Q).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <span>
#include <stdexcept>
#include <vector>

#include "eval_test_support.hpp"
#include "gladius/backend.hpp"
#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/mlp.hpp"
#include "gladius/policies.hpp"
#include "gladius/soft_bellman.hpp"
#include "host/cpu/mlp_chunks.hpp"

namespace gladius {
namespace {

EvaluationSummary evaluate(const char* env, const char* spec, int episodes, std::uint64_t seed,
                           int slots) {
  auto policy = make_batch_policy(spec, env, slots);
  return evaluate_policy(env, *policy, episodes, seed);
}

TEST(Evaluation, SameSeedSameNumbersOtherSeedOthers) {
  for (const char* env : {"CartPole-v1", "Acrobot-v1", "LunarLander-v3"}) {
    SCOPED_TRACE(env);
    const auto a = evaluate(env, "heuristic:0.3", 6, 11, 4);
    const auto b = evaluate(env, "heuristic:0.3", 6, 11, 4);
    const auto c = evaluate(env, "heuristic:0.3", 6, 12, 4);
    EXPECT_EQ(a.returns, b.returns);
    EXPECT_EQ(a.lengths, b.lengths);
    EXPECT_NE(a.returns, c.returns);
    // Seed 12 runs the episodes of seed 11 shifted by one: episode i uses seed S + i.
    for (int i = 0; i + 1 < 6; ++i) EXPECT_EQ(c.returns[i], a.returns[i + 1]);
  }
}

TEST(Evaluation, OutcomeDoesNotDependOnHowManyEpisodesRunAtOnce) {
  const auto one = evaluate("LunarLander-v3", "random", 9, 3, 1);
  const auto four = evaluate("LunarLander-v3", "random", 9, 3, 4);
  const auto all = evaluate("LunarLander-v3", "random", 9, 3, 64);
  EXPECT_EQ(one.returns, four.returns);
  EXPECT_EQ(one.returns, all.returns);
  EXPECT_EQ(one.lengths, all.lengths);
}

TEST(Evaluation, EpisodesMatchSingleEnvironmentRollouts) {
  // Episode i of an evaluation is run_episode with a policy and environment seeded by S + i.
  const auto s = evaluate("Acrobot-v1", "heuristic:0.2", 5, 40, 3);
  auto env = make_env("Acrobot-v1");
  for (int i = 0; i < 5; ++i) {
    auto policy = make_policy("heuristic:0.2", "Acrobot-v1", 40 + i);
    const EpisodeOutcome o = run_episode(*env, *policy, 40 + i);
    EXPECT_EQ(s.returns[i], o.total_reward) << "episode " << i;
    EXPECT_EQ(s.lengths[i], o.length) << "episode " << i;
  }
}

TEST(Evaluation, Statistics) {
  const EvaluationSummary s = summarize_episodes({1.0, 2.0, 6.0}, {10, 20, 30});
  EXPECT_EQ(s.episodes, 3);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(14.0 / 3.0));  // population std, as numpy's default
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 6.0);
  EXPECT_DOUBLE_EQ(s.mean_length, 20.0);
  EXPECT_THROW(summarize_episodes({}, {}), std::invalid_argument);
  auto policy = make_batch_policy("random", "CartPole-v1", 2);
  EXPECT_THROW(evaluate_policy("CartPole-v1", *policy, 0, 0), std::invalid_argument);
}

TEST(Evaluation, ReferencePoliciesScoreAsDocumented) {
  EXPECT_NEAR(evaluate("CartPole-v1", "random", 200, 0, 64).mean, 22.6, 3.0);
  EXPECT_EQ(evaluate("CartPole-v1", "heuristic", 5, 0, 5).mean, 500.0);
}

TEST(Evaluation, SpecParserNamesTheAcceptedForms) {
  for (const char* spec : {"bogus", "heuristic:2", "ppo:", "greedy", "softmax"}) {
    try {
      make_batch_policy(spec, "CartPole-v1", 1);
      ADD_FAILURE() << spec << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(spec), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(make_batch_policy("random", "Pong-v5", 1), std::invalid_argument);
}

// Q(s) = W s + b with W rows chosen so that action 1 scores theta + 0.5 theta_dot: the greedy
// policy of this Q is the CartPole controller.
Checkpoint controller_checkpoint() {
  return test::linear_q_checkpoint(4, 2, {0, 0, 0, 0, 0, 0, 1.0f, 0.5f}, {0, 0});
}

TEST(QPolicy, GreedyPicksTheArgmax) {
  auto backend = make_cpu_backend(1);
  // Three actions over a 2-d observation: Q = (x0, x1, -x0 - x1 + 0.5).
  const Checkpoint c = test::linear_q_checkpoint(2, 3, {1, 0, 0, 1, -1, -1}, {0, 0, 0.5f});
  auto policy = make_q_policy(*backend, MlpLayout(c.acting_network().spec),
                              c.acting_network().params, QPolicyKind::kGreedy, 1.0f, 5);
  const std::vector<float> obs = {2, 1, 1, 3, -1, -2, 0, 0, 7, 7};
  const std::vector<std::uint8_t> active = {1, 1, 1, 1, 0};
  std::vector<int> actions(5, -1);
  policy->act(obs, active, actions);
  EXPECT_EQ(actions, (std::vector<int>{0, 1, 2, 2, -1}));  // inactive row untouched
  // Ties go to the lowest action: Q = (0.25, 0.25, 0) at x = (0.25, 0.25).
  const std::vector<float> tie = {0.25f, 0.25f, 0, 0, 0, 0, 0, 0, 0, 0};
  policy->act(tie, std::vector<std::uint8_t>{1, 0, 0, 0, 0}, actions);
  EXPECT_EQ(actions[0], 0);
}

TEST(QPolicy, GreedyOfAControllerShapedQScoresLikeTheController) {
  auto backend = make_cpu_backend(1);
  const Checkpoint c = controller_checkpoint();
  auto greedy = make_q_policy(*backend, MlpLayout(c.acting_network().spec),
                              c.acting_network().params, QPolicyKind::kGreedy, 1.0f, 4);
  const auto q = evaluate_policy("CartPole-v1", *greedy, 4, 5);
  const auto h = evaluate("CartPole-v1", "heuristic", 4, 5, 4);
  EXPECT_EQ(q.returns, h.returns);
  EXPECT_EQ(q.mean, 500.0);
}

TEST(QPolicy, SoftmaxSamplesPiAndIsSeeded) {
  auto backend = make_cpu_backend(1);
  // Constant Q = (0, 1, 2) with lambda 1: pi = softmax(0, 1, 2).
  const Checkpoint c = test::linear_q_checkpoint(2, 3, {0, 0, 0, 0, 0, 0}, {0, 1, 2});
  const MlpLayout layout(c.acting_network().spec);
  std::vector<float> pi(3);
  const float q[3] = {0, 1, 2};
  soft_policy(q, 3, 1.0f, pi.data());
  constexpr int kSlots = 50, kSteps = 200;
  auto a = make_q_policy(*backend, layout, c.acting_network().params, QPolicyKind::kSoftmax, 1.0f,
                         kSlots);
  auto b = make_q_policy(*backend, layout, c.acting_network().params, QPolicyKind::kSoftmax, 1.0f,
                         kSlots);
  for (int i = 0; i < kSlots; ++i) {
    a->begin_episode(i, 100 + static_cast<std::uint64_t>(i));
    b->begin_episode(i, 100 + static_cast<std::uint64_t>(i));
  }
  const std::vector<float> obs(2 * kSlots, 0.0f);
  const std::vector<std::uint8_t> active(kSlots, 1);
  std::vector<int> xa(kSlots), xb(kSlots);
  std::vector<int> counts(3, 0);
  for (int t = 0; t < kSteps; ++t) {
    a->act(obs, active, xa);
    b->act(obs, active, xb);
    ASSERT_EQ(xa, xb);
    for (int x : xa) ++counts.at(static_cast<std::size_t>(x));
  }
  const double n = kSlots * kSteps;
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(counts[k] / n, pi[k], 0.015) << "action " << k;
}

TEST(QPolicy, RefusesAMismatchedNetwork) {
  const Checkpoint c = controller_checkpoint();
  try {
    check_q_network_fits(c.acting_network().spec, "LunarLander-v3", "ckpt");
    ADD_FAILURE() << "accepted a CartPole Q for LunarLander";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("obs dim 4"), std::string::npos) << m;
    EXPECT_NE(m.find("obs dim 8"), std::string::npos) << m;
    EXPECT_NE(m.find("4 actions"), std::string::npos) << m;
  }
  EXPECT_NO_THROW(check_q_network_fits(c.acting_network().spec, "CartPole-v1", "ckpt"));
  auto backend = make_cpu_backend(1);
  EXPECT_THROW(make_q_policy(*backend, MlpLayout(c.acting_network().spec),
                             std::vector<float>(3, 0.0f), QPolicyKind::kGreedy, 1.0f, 1),
               std::invalid_argument);
}

// Evaluating R replicas side by side gives each replica exactly the episodes it plays alone,
// greedy and softmax, whatever the other replicas do (their networks differ).
TEST(QPolicy, ReplicasEvaluatedTogetherMatchEachAlone) {
  auto backend = make_cpu_backend(1);
  const MlpLayout layout(MlpSpec{4, {16}, 2});
  constexpr int kReplicas = 3, kEpisodes = 4;
  const std::vector<float> lambdas = {0.5f, 1.0f, 2.0f};
  std::vector<float> params(kReplicas * layout.stride());
  for (int r = 0; r < kReplicas; ++r)
    orthogonal_init(layout, 40 + r, 1.0f, params.data() + r * layout.stride());
  for (const QPolicyKind kind : {QPolicyKind::kGreedy, QPolicyKind::kSoftmax}) {
    auto together = make_replica_q_policy(*backend, layout, params, kind, lambdas, kEpisodes);
    const std::vector<EvaluationSummary> all =
        evaluate_replica_policies("CartPole-v1", *together, kReplicas, kEpisodes, 7);
    ASSERT_EQ(all.size(), std::size_t(kReplicas));
    for (int r = 0; r < kReplicas; ++r) {
      const std::span<const float> mine(params.data() + r * layout.stride(), layout.stride());
      auto alone = make_q_policy(*backend, layout, mine, kind, lambdas[r], kEpisodes);
      const EvaluationSummary one = evaluate_policy("CartPole-v1", *alone, kEpisodes, 7);
      EXPECT_EQ(all[r].returns, one.returns) << "replica " << r;
      EXPECT_EQ(all[r].lengths, one.lengths) << "replica " << r;
    }
  }
  auto wrong = make_replica_q_policy(*backend, layout, params, QPolicyKind::kGreedy, lambdas, 2);
  EXPECT_THROW(evaluate_replica_policies("CartPole-v1", *wrong, kReplicas, kEpisodes, 7),
               std::invalid_argument);
  EXPECT_THROW(make_replica_q_policy(*backend, layout, params, QPolicyKind::kGreedy, {1.0f}, 2),
               std::invalid_argument);
}

// An ensemble acts on its members' mean Q: greedy picks argmax of (Q_1 + ... + Q_M) / M, computed
// here from each member alone; an ensemble of copies of one network acts as that network.
TEST(QPolicy, EnsembleActsOnTheMembersMeanQ) {
  auto backend = make_cpu_backend(1);
  const MlpLayout layout(MlpSpec{4, {16}, 3});
  constexpr int kMembers = 3, kSlots = 64;
  std::vector<float> params(kMembers * layout.stride());
  for (int m = 0; m < kMembers; ++m)
    orthogonal_init(layout, 70 + m, 1.0f, params.data() + m * layout.stride());
  std::vector<float> obs(kSlots * 4);
  for (std::size_t i = 0; i < obs.size(); ++i) obs[i] = std::sin(0.7f * static_cast<float>(i));
  const std::vector<std::uint8_t> active(kSlots, 1);
  auto ensemble = make_q_policy(*backend, layout, params, QPolicyKind::kGreedy, 1.0f, kSlots,
                                nullptr, kMembers);
  std::vector<int> actions(kSlots, -1);
  ensemble->act(obs, active, actions);
  std::vector<float> hidden(kSlots * layout.hidden_total()), sum(kSlots * 3, 0.0f), q(kSlots * 3);
  for (int m = 0; m < kMembers; ++m) {
    cpu::forward_rows(layout, kSlots, params.data() + m * layout.stride(), obs.data(),
                      hidden.data(), q.data());
    for (std::size_t i = 0; i < q.size(); ++i) sum[i] += q[i];
  }
  int differs_from_first = 0;
  std::vector<int> first(kSlots);
  auto alone =
      make_q_policy(*backend, layout, std::span<const float>(params).first(layout.stride()),
                    QPolicyKind::kGreedy, 1.0f, kSlots);
  alone->act(obs, active, first);
  for (int s = 0; s < kSlots; ++s) {
    const float* row = sum.data() + 3 * s;
    EXPECT_EQ(actions[s], std::max_element(row, row + 3) - row) << "slot " << s;
    differs_from_first += actions[s] != first[s];
  }
  EXPECT_GT(differs_from_first, 0);  // the members disagree somewhere, so the mean matters
  EXPECT_NE(ensemble->name().find("mean Q of 3 networks"), std::string::npos) << ensemble->name();

  std::vector<float> copies;
  for (int m = 0; m < kMembers; ++m)
    copies.insert(copies.end(), params.begin(), params.begin() + layout.stride());
  auto same = make_q_policy(*backend, layout, copies, QPolicyKind::kGreedy, 1.0f, kSlots, nullptr,
                            kMembers);
  std::vector<int> same_actions(kSlots);
  same->act(obs, active, same_actions);
  EXPECT_EQ(same_actions, first);
  EXPECT_THROW(make_q_policy(*backend, layout, params, QPolicyKind::kGreedy, 1.0f, 4, nullptr, 2),
               std::invalid_argument);
}

// Ensembles evaluated side by side (a run trained with --ensemble): policy p, the mean Q of
// networks p M .. p M + M - 1, plays exactly the episodes those M members play as one
// make_q_policy ensemble alone, greedy and softmax (with that policy's lambda).
TEST(QPolicy, EnsemblesEvaluatedTogetherMatchEachAlone) {
  auto backend = make_cpu_backend(1);
  const MlpLayout layout(MlpSpec{4, {16}, 2});
  constexpr int kPolicies = 2, kMembers = 3, kEpisodes = 4;
  const std::vector<float> lambdas = {0.5f, 2.0f};
  std::vector<float> params(kPolicies * kMembers * layout.stride());
  for (int n = 0; n < kPolicies * kMembers; ++n)
    orthogonal_init(layout, 90 + n, 1.0f, params.data() + n * layout.stride());
  for (const QPolicyKind kind : {QPolicyKind::kGreedy, QPolicyKind::kSoftmax}) {
    auto together = make_replica_q_policy(*backend, layout, params, kind, lambdas, kEpisodes,
                                          nullptr, kMembers);
    ASSERT_EQ(together->num_slots(), kPolicies * kEpisodes);
    const std::vector<EvaluationSummary> all =
        evaluate_replica_policies("CartPole-v1", *together, kPolicies, kEpisodes, 3);
    ASSERT_EQ(all.size(), std::size_t(kPolicies));
    for (int p = 0; p < kPolicies; ++p) {
      const std::span<const float> members(params.data() + p * kMembers * layout.stride(),
                                           kMembers * layout.stride());
      auto alone =
          make_q_policy(*backend, layout, members, kind, lambdas[p], kEpisodes, nullptr, kMembers);
      const EvaluationSummary one = evaluate_policy("CartPole-v1", *alone, kEpisodes, 3);
      EXPECT_EQ(all[p].returns, one.returns) << "policy " << p;
      EXPECT_EQ(all[p].lengths, one.lengths) << "policy " << p;
    }
  }
  // One policy's worth of networks too few.
  EXPECT_THROW(make_replica_q_policy(*backend, layout,
                                     std::span<const float>(params).first(
                                         (kPolicies * kMembers - 1) * layout.stride()),
                                     QPolicyKind::kGreedy, lambdas, kEpisodes, nullptr, kMembers),
               std::invalid_argument);
}

// A softmax policy's name gives its temperature, or says that each replica has its own.
TEST(QPolicy, SoftmaxNameSaysWhichLambda) {
  auto backend = make_cpu_backend(1);
  const MlpLayout layout(MlpSpec{4, {8}, 2});
  const std::vector<float> params(2 * layout.stride(), 0.0f);
  const auto mixed =
      make_replica_q_policy(*backend, layout, params, QPolicyKind::kSoftmax, {0.5f, 2.0f}, 1);
  EXPECT_EQ(mixed->name(), "softmax (each replica's lambda)");
  const auto same =
      make_replica_q_policy(*backend, layout, params, QPolicyKind::kSoftmax, {0.5f, 0.5f}, 1);
  EXPECT_EQ(same->name(), "softmax (lambda " + std::to_string(0.5f) + ")");
}

}  // namespace
}  // namespace gladius
