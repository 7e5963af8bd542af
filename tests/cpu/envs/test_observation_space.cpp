// The observation spaces of gladius/observation_space.hpp: every observation an environment
// returns lies in its Box, and an unknown id is refused. (tests/python/ compares the Boxes with
// Gymnasium's own observation_space.)
#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>
#include <string>

#include "gladius/envs.hpp"
#include "gladius/observation_space.hpp"

namespace {

void expect_inside(const gladius::ObservationBox& box, const std::vector<float>& obs,
                   const std::string& where) {
  ASSERT_EQ(obs.size(), box.low.size()) << where;
  for (std::size_t i = 0; i < obs.size(); ++i) {
    EXPECT_GE(obs[i], box.low[i]) << where << ", dimension " << i;
    EXPECT_LE(obs[i], box.high[i]) << where << ", dimension " << i;
  }
}

TEST(ObservationSpace, EveryObservationOfWholeEpisodesIsInTheBox) {
  for (const std::string& id : gladius::known_env_ids()) {
    const gladius::ObservationBox box = gladius::observation_box(id);
    auto env = gladius::make_env(id);
    ASSERT_EQ(box.low.size(), static_cast<std::size_t>(env->observation_dim())) << id;
    ASSERT_EQ(box.high.size(), box.low.size()) << id;
    std::uint64_t lcg = 12345;
    for (std::uint64_t seed = 0; seed < 5; ++seed) {
      expect_inside(box, env->reset(seed), id + " reset " + std::to_string(seed));
      while (!env->episode_over()) {
        lcg = lcg * 6364136223846793005ull + 1442695040888963407ull;
        const int action = static_cast<int>((lcg >> 33) % env->num_actions());
        const gladius::StepResult r = env->step(action);
        expect_inside(
            box, r.observation,
            id + " seed " + std::to_string(seed) + " step " + std::to_string(env->elapsed_steps()));
      }
    }
  }
}

TEST(ObservationSpace, UnknownIdIsRefusedNamingTheKnownOnes) {
  try {
    gladius::observation_box("Pendulum-v1");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("Pendulum-v1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("CartPole-v1"), std::string::npos) << e.what();
  }
}

}  // namespace
