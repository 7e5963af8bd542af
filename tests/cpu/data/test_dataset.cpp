// flatten_episodes semantics and Dataset::validate.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/dataset.hpp"

namespace gladius {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// Observation value k of row t of episode e, distinct everywhere so misplaced rows show.
float obs_value(int e, int t, int k) {
  return static_cast<float>(100 * e + 10 * t + k);
}

Episode make_episode(int e, int steps, int obs_dim, bool terminated) {
  Episode ep;
  for (int t = 0; t <= steps; ++t) {
    for (int k = 0; k < obs_dim; ++k) ep.observations.push_back(obs_value(e, t, k));
  }
  for (int t = 0; t < steps; ++t) {
    ep.actions.push_back((e + t) % 3);
    ep.rewards.push_back(0.1 * (t + 1) + e);
    const bool last = t == steps - 1;
    ep.terminations.push_back(last && terminated ? 1 : 0);
    ep.truncations.push_back(last && !terminated ? 1 : 0);
  }
  return ep;
}

template <class F>
std::string invalid_argument_message(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected std::invalid_argument";
  return "";
}

TEST(FlattenEpisodes, PairsEachStepWithItsNextObservation) {
  const int obs_dim = 2;
  const std::vector<Episode> episodes = {make_episode(0, 3, obs_dim, true),
                                         make_episode(1, 2, obs_dim, false)};
  const Dataset d = flatten_episodes(episodes, obs_dim, 3);
  ASSERT_EQ(d.size(), 5);
  EXPECT_EQ(d.obs_dim, obs_dim);
  EXPECT_EQ(d.num_actions, 3);

  struct Row {
    int episode, step;
  };
  const Row rows[] = {{0, 0}, {0, 1}, {0, 2}, {1, 0}, {1, 1}};
  for (int i = 0; i < 5; ++i) {
    const auto [e, t] = rows[i];
    for (int k = 0; k < obs_dim; ++k) {
      EXPECT_EQ(d.obs[static_cast<std::size_t>(i * obs_dim + k)], obs_value(e, t, k)) << i;
      // s_{t+1} comes from the same episode, also at its last step (no bleed into the next).
      EXPECT_EQ(d.next_obs[static_cast<std::size_t>(i * obs_dim + k)], obs_value(e, t + 1, k)) << i;
    }
    EXPECT_EQ(d.action[static_cast<std::size_t>(i)], (e + t) % 3);
    EXPECT_EQ(d.reward[static_cast<std::size_t>(i)], static_cast<float>(0.1 * (t + 1) + e));
  }
  EXPECT_EQ(d.terminated, (std::vector<std::uint8_t>{0, 0, 1, 0, 0}));
  EXPECT_EQ(d.truncated, (std::vector<std::uint8_t>{0, 0, 0, 0, 1}));
}

TEST(FlattenEpisodes, SkipsEmptyEpisodes) {
  const std::vector<Episode> episodes = {make_episode(0, 0, 3, true), make_episode(1, 2, 3, true),
                                         make_episode(2, 0, 3, true)};
  const Dataset d = flatten_episodes(episodes, 3, 3);
  ASSERT_EQ(d.size(), 2);
  EXPECT_EQ(d.obs[0], obs_value(1, 0, 0));
  EXPECT_EQ(d.next_obs[3], obs_value(1, 2, 0));
}

TEST(FlattenEpisodes, RejectsInconsistentEpisodes) {
  std::vector<Episode> episodes = {make_episode(0, 2, 2, true), make_episode(1, 3, 2, true)};
  episodes[1].observations.resize(3 * 2);  // T rows instead of T + 1
  EXPECT_THAT(invalid_argument_message([&] { flatten_episodes(episodes, 2, 3); }),
              AllOf(HasSubstr("episode 1"), HasSubstr("observations"), HasSubstr("T + 1")));

  episodes = {make_episode(0, 2, 2, true)};
  episodes[0].truncations.pop_back();
  EXPECT_THAT(invalid_argument_message([&] { flatten_episodes(episodes, 2, 3); }),
              AllOf(HasSubstr("episode 0"), HasSubstr("truncations")));

  episodes = {make_episode(0, 2, 2, true), make_episode(1, 4, 2, true)};
  episodes[1].actions[3] = 3;
  EXPECT_THAT(invalid_argument_message([&] { flatten_episodes(episodes, 2, 3); }),
              AllOf(HasSubstr("episode 1"), HasSubstr("actions row 3"), HasSubstr("[0, 3)")));

  EXPECT_THAT(invalid_argument_message([&] { flatten_episodes(episodes, 0, 3); }),
              HasSubstr("obs_dim"));
  EXPECT_THAT(invalid_argument_message([&] { flatten_episodes({}, 2, 3); }),
              HasSubstr("no transitions"));
}

Dataset small_dataset() {
  return flatten_episodes({make_episode(0, 4, 3, true)}, 3, 3);
}

TEST(DatasetValidate, AcceptsAConsistentDataset) {
  EXPECT_NO_THROW(small_dataset().validate("test"));
}

TEST(DatasetValidate, NamesTheFieldOfASizeMismatch) {
  Dataset d = small_dataset();
  d.next_obs.pop_back();
  EXPECT_THAT(invalid_argument_message([&] { d.validate("my.hdf5"); }),
              AllOf(HasSubstr("my.hdf5"), HasSubstr("next_obs"), HasSubstr("has 11 entries"),
                    HasSubstr("expected 12")));
  d = small_dataset();
  d.reward.push_back(0);
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }), HasSubstr("reward"));
  d = small_dataset();
  d.terminated.clear();
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }), HasSubstr("terminated"));
}

TEST(DatasetValidate, NamesRowAndColumnOfANonFiniteObservation) {
  Dataset d = small_dataset();
  d.obs[2 * 3 + 1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }),
              AllOf(HasSubstr("obs row 2 column 1"), HasSubstr("finite")));
  d = small_dataset();
  d.next_obs[3 * 3] = std::numeric_limits<float>::infinity();
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }),
              HasSubstr("next_obs row 3 column 0"));
  d = small_dataset();
  d.reward[1] = -std::numeric_limits<float>::infinity();
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }), HasSubstr("reward row 1"));
}

TEST(DatasetValidate, RejectsActionsOutsideTheRange) {
  Dataset d = small_dataset();
  d.action[3] = 3;
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }),
              AllOf(HasSubstr("action row 3"), HasSubstr("is 3"), HasSubstr("[0, 3)")));
  d.action[3] = -1;
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }), HasSubstr("is -1"));
}

TEST(DatasetValidate, RejectsBadFlagsShapesAndEmptiness) {
  Dataset d = small_dataset();
  d.truncated[2] = 2;
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }),
              AllOf(HasSubstr("truncated row 2"), HasSubstr("0 or 1")));
  d = small_dataset();
  d.obs_dim = 0;
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }), HasSubstr("obs_dim"));
  d = small_dataset();
  d.num_actions = 0;
  EXPECT_THAT(invalid_argument_message([&] { d.validate("x"); }), HasSubstr("num_actions"));
  Dataset empty;
  empty.obs_dim = 3;
  empty.num_actions = 2;
  EXPECT_THAT(invalid_argument_message([&] { empty.validate("x"); }), HasSubstr("no transitions"));
}

}  // namespace
}  // namespace gladius
