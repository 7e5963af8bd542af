// Reference policies: the spec parser, the random and noisy policies' statistics, and what each
// controller achieves.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/envs.hpp"
#include "gladius/policies.hpp"

namespace {

double mean_return(const char* env_id, const char* spec, int episodes) {
  auto env = gladius::make_env(env_id);
  double total = 0;
  for (int seed = 0; seed < episodes; ++seed) {
    auto policy = gladius::make_policy(spec, env_id, seed);
    total += gladius::run_episode(*env, *policy, seed).total_reward;
  }
  return total / episodes;
}

TEST(Policies, RandomIsUniformAndSeeded) {
  auto a = gladius::make_random_policy(4, 9);
  auto b = gladius::make_random_policy(4, 9);
  auto c = gladius::make_random_policy(4, 10);
  const std::vector<float> obs(8, 0.0f);
  std::vector<int> counts(4, 0);
  int same_as_other_seed = 0;
  constexpr int kDraws = 8000;
  for (int i = 0; i < kDraws; ++i) {
    const int x = a->act(obs);
    ASSERT_EQ(x, b->act(obs));
    same_as_other_seed += x == c->act(obs);
    ++counts.at(x);
  }
  for (int n : counts) EXPECT_NEAR(n, kDraws / 4, 150);
  EXPECT_NEAR(same_as_other_seed, kDraws / 4, 150);
}

TEST(Policies, EpsilonNoisyMixesInRandomActions) {
  auto greedy = gladius::make_policy("heuristic", "Acrobot-v1", 0);
  auto noisy = gladius::make_policy("heuristic:0.3", "Acrobot-v1", 0);
  auto never = gladius::make_policy("heuristic:0", "Acrobot-v1", 0);
  std::vector<float> obs(6, 0.0f);
  int differ = 0;
  constexpr int kDraws = 9000;
  for (int i = 0; i < kDraws; ++i) {
    obs[5] = (i % 2) ? 1.0f : -1.0f;
    const int g = greedy->act(obs);
    differ += noisy->act(obs) != g;
    EXPECT_EQ(never->act(obs), g);
  }
  // A random action differs from the greedy one 2 times in 3 (3 actions).
  EXPECT_NEAR(differ, kDraws * 0.3 * 2 / 3, 120);
}

TEST(Policies, SpecParserRefusesNonsense) {
  for (const char* spec : {"", "greedy", "heuristic:", "heuristic:1.5", "heuristic:-0.1",
                           "heuristic:0.3x", "random:0.1"}) {
    EXPECT_THROW(gladius::make_policy(spec, "CartPole-v1", 0), std::invalid_argument) << spec;
  }
  EXPECT_THROW(gladius::make_policy("random", "MountainCar-v0", 0), std::invalid_argument);
  EXPECT_THROW(gladius::make_heuristic_policy("MountainCar-v0"), std::invalid_argument);
  EXPECT_NO_THROW(gladius::make_policy("heuristic:1", "LunarLander-v3", 0));
}

TEST(Policies, ControllersBeatRandom) {
  EXPECT_EQ(mean_return("CartPole-v1", "heuristic", 10), 500.0);
  EXPECT_LT(mean_return("CartPole-v1", "random", 10), 60.0);
  EXPECT_GT(mean_return("Acrobot-v1", "heuristic", 10), -150.0);
  EXPECT_LT(mean_return("Acrobot-v1", "random", 5), -400.0);
}

// Gymnasium's heuristic() decisions on hand-made observations.
TEST(Policies, LunarLanderHeuristicDecisions) {
  auto h = gladius::make_heuristic_policy("LunarLander-v3");
  using Obs = std::vector<float>;
  EXPECT_EQ(h->act(Obs{0, 0, 0, -1, 0, 0, 0, 0}), 2);        // falling: main engine
  EXPECT_EQ(h->act(Obs{0, 1, 0, 0, 0.5f, 0, 0, 0}), 3);      // tilted left: right engine
  EXPECT_EQ(h->act(Obs{0, 1, 0, 0, -0.5f, 0, 0, 0}), 1);     // tilted right: left engine
  EXPECT_EQ(h->act(Obs{0, 1, 0, 0, 0, 0, 0, 0}), 0);         // high, level, still: nothing
  EXPECT_EQ(h->act(Obs{0, 0, 0, 0, 0.5f, 0, 1, 0}), 0);      // leg down, not falling: nothing
  EXPECT_EQ(h->act(Obs{0, 0, 0, -0.2f, 0.5f, 0, 0, 1}), 2);  // leg down, falling: brake
}

}  // namespace
