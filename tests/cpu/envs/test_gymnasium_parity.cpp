// Step-by-step parity with Gymnasium 1.4 (reference files written by
// tests/data/make_gymnasium_references.py): same start state, same actions, same float32
// observations, rewards and terminated / truncated flags at every step.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gladius/envs.hpp"

namespace {

// Relative to the value's size, floored at 1: Acrobot's joint velocities reach 9 pi, where one
// float32 step is 2e-6.
constexpr double kObservationTolerance = 1e-6;

nlohmann::json load_reference(const std::string& name) {
  const std::string path = std::string(GLADIUS_TEST_DATA_DIR) + "/gymnasium/" + name;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open reference file " + path);
  return nlohmann::json::parse(in);
}

// Replays every episode of the file; `max_error` gets the largest scaled observation error.
void replay(const std::string& file, double& max_error) {
  const nlohmann::json ref = load_reference(file);
  const std::string env_id = ref.at("env_id").get<std::string>();
  max_error = 0;
  for (const auto& episode : ref.at("episodes")) {
    SCOPED_TRACE(env_id + " episode " + episode.at("name").get<std::string>());
    auto env = gladius::make_env(env_id);
    env->reset(0);
    const auto start = episode.at("start_state").get<std::vector<double>>();
    env->set_state(start);
    const auto& actions = episode.at("actions");
    for (std::size_t t = 0; t < actions.size(); ++t) {
      SCOPED_TRACE("step " + std::to_string(t + 1));
      const gladius::StepResult r = env->step(actions[t].get<int>());
      const auto expected = episode.at("observations")[t].get<std::vector<double>>();
      ASSERT_EQ(r.observation.size(), expected.size());
      for (std::size_t i = 0; i < expected.size(); ++i) {
        const double want = static_cast<double>(static_cast<float>(expected[i]));
        const double error = std::abs(r.observation[i] - want) / std::max(1.0, std::abs(want));
        max_error = std::max(max_error, error);
        EXPECT_LE(error, kObservationTolerance) << "observation[" << i << "]";
      }
      EXPECT_EQ(r.reward, episode.at("rewards")[t].get<double>());
      EXPECT_EQ(r.terminated, episode.at("terminated")[t].get<bool>());
      EXPECT_EQ(r.truncated, episode.at("truncated")[t].get<bool>());
    }
    EXPECT_TRUE(env->episode_over()) << "the reference episode ended; ours did not";
  }
}

TEST(GymnasiumParity, CartPoleMatchesStepByStep) {
  double max_error = 0;
  replay("cart_pole_v1_trajectories.json", max_error);
  std::printf("CartPole-v1 max scaled observation error vs Gymnasium: %.3g\n", max_error);
}

TEST(GymnasiumParity, AcrobotMatchesStepByStep) {
  double max_error = 0;
  replay("acrobot_v1_trajectories.json", max_error);
  std::printf("Acrobot-v1 max scaled observation error vs Gymnasium: %.3g\n", max_error);
}

TEST(GymnasiumParity, ReferencesCoverTruncationAndTermination) {
  for (const char* file : {"cart_pole_v1_trajectories.json", "acrobot_v1_trajectories.json"}) {
    const nlohmann::json ref = load_reference(file);
    bool truncated = false, terminated = false;
    for (const auto& episode : ref.at("episodes")) {
      truncated = truncated || episode.at("truncated").back().get<bool>();
      terminated = terminated || episode.at("terminated").back().get<bool>();
    }
    EXPECT_TRUE(truncated) << file;
    EXPECT_TRUE(terminated) << file;
  }
}

}  // namespace
