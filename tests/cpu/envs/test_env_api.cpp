// The Env contract: registry, argument checks, seeding, reset distributions, and the
// termination / truncation flags of Gymnasium's TimeLimit.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/envs.hpp"
#include "gladius/policies.hpp"

namespace {

const std::vector<std::string> kIds = {"CartPole-v1", "Acrobot-v1", "LunarLander-v3"};

struct Trajectory {
  std::vector<std::vector<float>> observations;
  std::vector<double> rewards;
};

// Reset with `seed`, then up to `steps` steps of a fixed action cycle.
Trajectory roll(gladius::Env& env, std::uint64_t seed, int steps) {
  Trajectory t;
  t.observations.push_back(env.reset(seed));
  for (int i = 0; i < steps && !env.episode_over(); ++i) {
    gladius::StepResult r = env.step((i * 7 / 3) % env.num_actions());
    t.observations.push_back(std::move(r.observation));
    t.rewards.push_back(r.reward);
  }
  return t;
}

TEST(EnvRegistry, KnownIdsAndShapes) {
  EXPECT_EQ(gladius::known_env_ids(), kIds);
  const int obs_dims[] = {4, 6, 8}, actions[] = {2, 3, 4}, limits[] = {500, 500, 1000};
  for (std::size_t i = 0; i < kIds.size(); ++i) {
    auto env = gladius::make_env(kIds[i]);
    EXPECT_EQ(env->id(), kIds[i]);
    EXPECT_EQ(env->observation_dim(), obs_dims[i]);
    EXPECT_EQ(env->num_actions(), actions[i]);
    EXPECT_EQ(env->max_episode_steps(), limits[i]);
    EXPECT_EQ(env->reset(1).size(), static_cast<std::size_t>(obs_dims[i]));
  }
}

TEST(EnvRegistry, UnknownNameListsKnownOnes) {
  try {
    gladius::make_env("CartPole-v0");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("CartPole-v0"), std::string::npos) << message;
    for (const auto& id : kIds) EXPECT_NE(message.find(id), std::string::npos) << message;
  }
}

TEST(EnvContract, RefusesBadUse) {
  for (const auto& id : kIds) {
    SCOPED_TRACE(id);
    auto env = gladius::make_env(id);
    EXPECT_THROW(env->step(0), std::logic_error);  // before reset
    env->reset(0);
    EXPECT_THROW(env->step(-1), std::out_of_range);
    EXPECT_THROW(env->step(env->num_actions()), std::out_of_range);
    EXPECT_EQ(env->elapsed_steps(), 0) << "a refused action must not count as a step";
    while (!env->episode_over()) env->step(0);
    EXPECT_THROW(env->step(0), std::logic_error);  // after the episode ended
    env->reset(1);
    EXPECT_NO_THROW(env->step(0));
  }
}

TEST(EnvContract, SetStateChecksSizeAndRoundTrips) {
  for (const char* id : {"CartPole-v1", "Acrobot-v1"}) {
    SCOPED_TRACE(id);
    auto env = gladius::make_env(id);
    const std::vector<double> state = {0.01, -0.02, 0.03, -0.04};
    EXPECT_THROW(env->set_state(state), std::logic_error);  // before reset
    env->reset(0);
    env->set_state(state);
    EXPECT_EQ(env->state(), state);
    const std::vector<double> short_state = {0.0, 0.0, 0.0};
    EXPECT_THROW(env->set_state(short_state), std::invalid_argument);
  }
}

TEST(EnvSeeding, SameSeedSameTrajectoryOtherSeedOtherStart) {
  for (const auto& id : kIds) {
    SCOPED_TRACE(id);
    auto a = gladius::make_env(id);
    auto b = gladius::make_env(id);
    const Trajectory first = roll(*a, 42, 200);
    roll(*a, 7, 50);  // an episode in between must not leak into the next seeded one
    const Trajectory again = roll(*a, 42, 200);
    const Trajectory other_instance = roll(*b, 42, 200);
    EXPECT_EQ(first.observations, again.observations);
    EXPECT_EQ(first.rewards, again.rewards);
    EXPECT_EQ(first.observations, other_instance.observations);
    EXPECT_NE(roll(*a, 43, 0).observations.front(), first.observations.front());
  }
}

TEST(EnvSeeding, UnseededResetContinuesTheStream) {
  for (const auto& id : kIds) {
    SCOPED_TRACE(id);
    auto a = gladius::make_env(id);
    auto b = gladius::make_env(id);
    const std::vector<float> seeded = a->reset(5);
    const std::vector<float> next = a->reset();
    EXPECT_NE(seeded, next);
    b->reset(5);
    EXPECT_EQ(b->reset(), next);
    // Without any seed the stream starts as seed 0 (reproducible, unlike Gymnasium's entropy).
    auto c = gladius::make_env(id);
    auto d = gladius::make_env(id);
    EXPECT_EQ(c->reset(), d->reset(0));
  }
}

// Each entry ~ U(low, high): range, mean and variance over many seeds.
void expect_uniform(const std::vector<std::vector<double>>& samples, double low, double high) {
  const double n = static_cast<double>(samples.size());
  const double mean = (low + high) / 2, var = (high - low) * (high - low) / 12;
  for (std::size_t k = 0; k < samples.front().size(); ++k) {
    double sum = 0, sum_sq = 0;
    for (const auto& s : samples) {
      EXPECT_GE(s[k], low);
      EXPECT_LE(s[k], high);
      sum += s[k];
      sum_sq += (s[k] - mean) * (s[k] - mean);
    }
    EXPECT_NEAR(sum / n, mean, 5 * std::sqrt(var / n)) << "entry " << k;
    EXPECT_NEAR(sum_sq / n, var, 0.1 * var) << "entry " << k;
  }
}

TEST(EnvSeeding, ResetDistributionsAreGymnasiums) {
  constexpr int kSeeds = 4000;
  auto cart_pole = gladius::make_env("CartPole-v1");
  auto acrobot = gladius::make_env("Acrobot-v1");
  std::vector<std::vector<double>> cart_pole_states, acrobot_states;
  for (int seed = 0; seed < kSeeds; ++seed) {
    cart_pole->reset(seed);
    cart_pole_states.push_back(cart_pole->state());
    acrobot->reset(seed);
    acrobot_states.push_back(acrobot->state());
    for (double s : acrobot_states.back()) {
      EXPECT_EQ(s, static_cast<double>(static_cast<float>(s))) << "Acrobot resets in float32";
    }
  }
  expect_uniform(cart_pole_states, -0.05, 0.05);
  expect_uniform(acrobot_states, -0.1, 0.1);
}

TEST(EnvTimeLimit, CartPoleBalancedEpisodeIsTruncatedAt500) {
  auto env = gladius::make_env("CartPole-v1");
  auto policy = gladius::make_heuristic_policy("CartPole-v1");
  const gladius::EpisodeOutcome o = gladius::run_episode(*env, *policy, 0);
  EXPECT_EQ(o.length, 500);
  EXPECT_EQ(o.total_reward, 500.0);
  EXPECT_TRUE(o.truncated);
  EXPECT_FALSE(o.terminated);
}

TEST(EnvTimeLimit, TerminationOnTheLastStepSetsBothFlags) {
  auto env = gladius::make_env("CartPole-v1");
  auto policy = gladius::make_heuristic_policy("CartPole-v1");
  std::vector<float> obs = env->reset(0);
  for (int t = 0; t < 499; ++t) {
    const gladius::StepResult r = env->step(policy->act(obs));
    ASSERT_FALSE(r.terminated || r.truncated) << "step " << t + 1;
    obs = r.observation;
  }
  // Put the cart at the track's edge moving out: step 500 both terminates and truncates.
  const std::vector<double> at_edge = {2.399, 1.0, 0.0, 0.0};
  env->set_state(at_edge);
  EXPECT_EQ(env->elapsed_steps(), 499) << "set_state leaves the time-limit count alone";
  const gladius::StepResult last = env->step(1);
  EXPECT_TRUE(last.terminated);
  EXPECT_TRUE(last.truncated);
  EXPECT_EQ(last.reward, 1.0);
}

TEST(EnvTimeLimit, AcrobotWithoutTorqueRunsOutTheClock) {
  auto env = gladius::make_env("Acrobot-v1");
  env->reset(3);
  double total = 0;
  gladius::StepResult r;
  while (!env->episode_over()) {
    r = env->step(1);
    total += r.reward;
  }
  EXPECT_EQ(env->elapsed_steps(), 500);
  EXPECT_EQ(total, -500.0);
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
}

TEST(EnvTermination, AcrobotSwingUpEndsWithZeroReward) {
  auto env = gladius::make_env("Acrobot-v1");
  auto policy = gladius::make_heuristic_policy("Acrobot-v1");
  std::vector<float> obs = env->reset(0);
  gladius::StepResult r;
  while (!env->episode_over()) {
    r = env->step(policy->act(obs));
    obs = r.observation;
  }
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_LT(env->elapsed_steps(), 500);
}

}  // namespace
