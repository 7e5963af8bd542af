// PPO: learning beats the random policy on CartPole within a small budget, training is
// deterministic, and the policy file round-trips and refuses damage.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <stdexcept>
#include <string>

#include "eval_test_support.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/ppo.hpp"

namespace gladius {
namespace {

PpoConfig cartpole_budget(std::int64_t steps) {
  PpoConfig c;
  c.env_id = "CartPole-v1";
  c.target_return = 1e9;  // never: run the whole budget
  c.max_steps = steps;
  c.seed = 3;
  return c;
}

TEST(Ppo, ImprovesOnTheRandomPolicyWithinASmallBudget) {
  const PpoPolicyFile trained = train_ppo(cartpole_budget(5 * 2048));
  EXPECT_FALSE(trained.reached_target);
  EXPECT_EQ(trained.steps, 5 * 2048);
  const auto dir = test::scratch_dir();
  const auto file = dir / "cartpole.gppo";
  save_ppo_policy(file, trained);
  auto ppo = make_batch_policy("ppo:" + file.string(), "CartPole-v1", 20);
  auto random = make_batch_policy("random", "CartPole-v1", 20);
  const double ppo_mean = evaluate_policy("CartPole-v1", *ppo, 40, 1000).mean;
  const double random_mean = evaluate_policy("CartPole-v1", *random, 40, 1000).mean;
  EXPECT_GT(ppo_mean, 2.5 * random_mean) << "ppo " << ppo_mean << " random " << random_mean;
}

TEST(Ppo, StopsAtTheTargetAndIsDeterministic) {
  PpoConfig c = cartpole_budget(60000);
  c.target_return = 60;
  std::int64_t rollouts = 0;
  const PpoPolicyFile a = train_ppo(c, [&](const PpoProgress&) { ++rollouts; });
  EXPECT_TRUE(a.reached_target);
  EXPECT_GE(a.recent_mean_return, 60.0);
  EXPECT_LT(a.steps, 60000);
  EXPECT_GT(rollouts, 0);
  const PpoPolicyFile b = train_ppo(c);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.policy_params, b.policy_params);
}

TEST(Ppo, PolicyFileRoundTripsAndRefusesDamage) {
  const PpoPolicyFile p = train_ppo(cartpole_budget(2048));
  const auto dir = test::scratch_dir();
  const auto file = dir / "p.gppo";
  save_ppo_policy(file, p);
  const PpoPolicyFile q = load_ppo_policy(file);
  EXPECT_EQ(q.env_id, "CartPole-v1");
  EXPECT_EQ(q.policy_spec, p.policy_spec);
  EXPECT_EQ(q.value_spec, p.value_spec);
  EXPECT_EQ(q.policy_params, p.policy_params);
  EXPECT_EQ(q.value_params, p.value_params);
  EXPECT_EQ(q.steps, p.steps);
  EXPECT_EQ(q.policy_spec.hidden, (std::vector<int>{64, 64}));

  std::string bytes = test::read_text(file);
  auto expect_refused = [&](const std::string& content, const char* why) {
    const auto bad = dir / "bad.gppo";
    std::ofstream(bad, std::ios::binary) << content;
    try {
      load_ppo_policy(bad);
      ADD_FAILURE() << "accepted a file with " << why;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
    }
  };
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 1);
  expect_refused(flipped, "a flipped bit");
  expect_refused(bytes.substr(0, bytes.size() - 9), "a truncated tail");
  expect_refused("GLADCKPT" + bytes.substr(8), "another magic");
  EXPECT_THROW(make_batch_policy("ppo:" + file.string(), "Acrobot-v1", 1), std::invalid_argument);
}

TEST(Ppo, ConfigIsValidated) {
  PpoConfig c = cartpole_budget(100);
  c.batch = 1;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = cartpole_budget(0);
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = cartpole_budget(100);
  c.env_id = "Pong-v5";
  EXPECT_THROW(c.validate(), std::invalid_argument);
  EXPECT_EQ(PpoConfig::default_target("CartPole-v1"), 200.0);
  EXPECT_EQ(PpoConfig::default_target("Acrobot-v1"), -150.0);
  EXPECT_EQ(PpoConfig::default_target("LunarLander-v3"), 50.0);
}

}  // namespace
}  // namespace gladius
