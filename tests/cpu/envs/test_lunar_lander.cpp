// LunarLander-v3 against Gymnasium's episode statistics (tests/data/gymnasium/
// lunar_lander_v3_returns.json). Box2D 2.4 here and pybox2d's 2.3 there differ in solver
// detail, so returns are compared as means over 100 seeded episodes, not step by step.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gladius/envs.hpp"
#include "gladius/policies.hpp"

namespace {

constexpr int kEpisodes = 100;  // seeds 0-99, as the reference numbers

// Against Gymnasium as shipped (numpy's stream, so independent episodes): the two means each
// carry a standard error of about 11 (random, std ~110-140) and 9 (heuristic, std ~80-95); the
// bands are about 3.5 combined standard errors.
constexpr double kRandomBand = 60.0;
constexpr double kHeuristicBand = 45.0;
// Against Gymnasium fed gladius's random stream (same terrain, push, dispersion and random
// actions per seed), paired per seed. Heuristic landings agree (mean paired difference ~ +5,
// standard error ~ 8). Random flights differ by a known ~ -23 (standard error ~ 6 over 300
// seeds): on a hard leg impact pybox2d's revolute limit gives way, the leg folds through it and
// the body strikes the ground (episode over), while Box2D 2.4's limit holds, the lander pivots
// on the leg and sometimes flies on into large negative shaping.
constexpr double kPairedHeuristicBand = 30.0;
constexpr double kPairedRandomBand = 50.0;

nlohmann::json reference() {
  const std::string path =
      std::string(GLADIUS_TEST_DATA_DIR) + "/gymnasium/lunar_lander_v3_returns.json";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open reference file " + path);
  return nlohmann::json::parse(in);
}

std::vector<double> returns(const std::string& policy_spec) {
  auto env = gladius::make_env("LunarLander-v3");
  std::vector<double> out;
  for (int seed = 0; seed < kEpisodes; ++seed) {
    auto policy = gladius::make_policy(policy_spec, "LunarLander-v3", seed);
    out.push_back(gladius::run_episode(*env, *policy, seed).total_reward);
  }
  return out;
}

double mean(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

class LunarLanderReturns : public ::testing::TestWithParam<const char*> {};

TEST_P(LunarLanderReturns, MeanReturnWithinBandOfGymnasium) {
  const std::string policy = GetParam();
  const nlohmann::json ref = reference().at(policy);
  const std::vector<double> ours = returns(policy);
  const double our_mean = mean(ours);

  const double gym_mean = ref.at("numpy_stream").at("seeds_0_99").at("mean_return").get<double>();
  const double band = policy == "random" ? kRandomBand : kHeuristicBand;
  std::printf("LunarLander-v3 %s over seeds 0-99: gladius %.1f, Gymnasium %.1f (band +-%.0f)\n",
              policy.c_str(), our_mean, gym_mean, band);
  EXPECT_NEAR(our_mean, gym_mean, band);

  const auto paired = ref.at("gladius_stream").at("seeds_0_99").at("returns");
  ASSERT_EQ(paired.size(), ours.size());
  double diff = 0;
  for (std::size_t i = 0; i < ours.size(); ++i) diff += ours[i] - paired[i].get<double>();
  diff /= static_cast<double>(ours.size());
  const double paired_band = policy == "random" ? kPairedRandomBand : kPairedHeuristicBand;
  std::printf("LunarLander-v3 %s, same random draws: mean paired difference %.1f (band +-%.0f)\n",
              policy.c_str(), diff, paired_band);
  EXPECT_NEAR(diff, 0.0, paired_band);
}

INSTANTIATE_TEST_SUITE_P(Policies, LunarLanderReturns, ::testing::Values("random", "heuristic"));

TEST(LunarLander, HeuristicLandsMostEpisodes) {
  auto env = gladius::make_env("LunarLander-v3");
  auto policy = gladius::make_heuristic_policy("LunarLander-v3");
  int landed = 0;
  constexpr int kTries = 20;
  for (int seed = 0; seed < kTries; ++seed) {
    const gladius::EpisodeOutcome o = gladius::run_episode(*env, *policy, seed);
    // A landing ends by the lander falling asleep (+100 on the last step, terminated).
    if (o.terminated && o.total_reward > 100) ++landed;
  }
  EXPECT_GE(landed, kTries * 3 / 4);
}

TEST(LunarLander, DoingNothingCrashes) {
  auto env = gladius::make_env("LunarLander-v3");
  env->reset(7);
  gladius::StepResult r;
  while (!env->episode_over()) r = env->step(0);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, -100.0);
}

TEST(LunarLander, ObservationLayoutAndResetStep) {
  auto env = gladius::make_env("LunarLander-v3");
  EXPECT_EQ(env->observation_dim(), 8);
  EXPECT_EQ(env->num_actions(), 4);
  EXPECT_EQ(env->max_episode_steps(), 1000);
  const std::vector<float> obs = env->reset(3);
  ASSERT_EQ(obs.size(), 8u);
  // Reset runs one no-op step from the top centre: near x = 0, y ~ 1.4, legs in the air.
  EXPECT_NEAR(obs[0], 0.0, 0.02);
  EXPECT_NEAR(obs[1], 1.4, 0.05);
  EXPECT_EQ(obs[6], 0.0f);
  EXPECT_EQ(obs[7], 0.0f);
  EXPECT_EQ(env->elapsed_steps(), 0);
  EXPECT_THROW(env->state(), std::logic_error);
  const std::vector<double> s = {0, 0, 0, 0};
  EXPECT_THROW(env->set_state(s), std::logic_error);
}

}  // namespace
