// VectorEnv: N copies in lock-step agree with N single environments.
#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "gladius/envs.hpp"
#include "gladius/policies.hpp"

namespace {

std::vector<float> row(const std::vector<float>& flat, int i, int dim) {
  return {flat.begin() + i * dim, flat.begin() + (i + 1) * dim};
}

TEST(VectorEnv, ResetSeedsCopyIWithSeedPlusI) {
  gladius::VectorEnv vec("Acrobot-v1", 3, false);
  const std::vector<float> obs = vec.reset(10);
  ASSERT_EQ(obs.size(), 3u * 6u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(row(obs, i, 6), gladius::make_env("Acrobot-v1")->reset(10 + i));
  }
}

TEST(VectorEnv, WithoutAutoResetFinishedCopiesFreezeAndReturnsMatchSingleRuns) {
  for (const char* id : {"CartPole-v1", "LunarLander-v3"}) {
    SCOPED_TRACE(id);
    constexpr int kN = 4;
    gladius::VectorEnv vec(id, kN, false);
    auto policy = gladius::make_heuristic_policy(id);
    std::vector<float> obs = vec.reset(100);
    std::vector<double> totals(kN, 0.0);
    std::vector<int> actions(kN);
    const int dim = vec.observation_dim();
    while (!vec.all_episodes_over()) {
      for (int i = 0; i < kN; ++i) actions[i] = policy->act(row(obs, i, dim));
      const gladius::VectorEnv::Batch& b = vec.step(actions);
      for (int i = 0; i < kN; ++i) totals[i] += b.rewards[i];
      obs = b.observations;
    }
    for (int i = 0; i < kN; ++i) {
      auto env = gladius::make_env(id);
      EXPECT_EQ(totals[i], gladius::run_episode(*env, *policy, 100 + i).total_reward);
    }
    const gladius::VectorEnv::Batch& frozen = vec.step(actions);
    for (int i = 0; i < kN; ++i) {
      EXPECT_EQ(frozen.rewards[i], 0.0);
      EXPECT_TRUE(frozen.terminated[i] || frozen.truncated[i]);
    }
  }
}

TEST(VectorEnv, AutoResetStartsTheNextEpisodeInTheSameStep) {
  gladius::VectorEnv vec("CartPole-v1", 2, true);
  auto single = gladius::make_env("CartPole-v1");
  vec.reset(5);
  single->reset(5);
  const std::vector<int> actions = {0, 0};  // always left: falls within a few dozen steps
  for (int t = 0; t < 200; ++t) {
    const gladius::VectorEnv::Batch& b = vec.step(actions);
    const gladius::StepResult r = single->step(0);
    EXPECT_EQ(b.terminated[0] != 0, r.terminated);
    if (single->episode_over()) {
      EXPECT_EQ(row(vec.final_observations(), 0, 4), r.observation);
      EXPECT_EQ(row(b.observations, 0, 4), single->reset()) << "step " << t;
    } else {
      EXPECT_EQ(row(b.observations, 0, 4), r.observation) << "step " << t;
    }
  }
  EXPECT_FALSE(vec.all_episodes_over());
}

TEST(VectorEnv, RefusesBadArguments) {
  EXPECT_THROW(gladius::VectorEnv("CartPole-v1", 0, false), std::invalid_argument);
  EXPECT_THROW(gladius::VectorEnv("Pong-v5", 2, false), std::invalid_argument);
  gladius::VectorEnv vec("CartPole-v1", 2, false);
  vec.reset(0);
  const std::vector<int> too_few = {1};
  EXPECT_THROW(vec.step(too_few), std::invalid_argument);
  const std::vector<int> out_of_range = {0, 2};
  EXPECT_THROW(vec.step(out_of_range), std::out_of_range);
}

}  // namespace
