// load_minari against the committed fixtures (tests/data/make_minari_fixtures.py): a dataset
// written by the real minari package, a Minari 0.4 file, lenient dtypes, and one file per defect.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gladius/dataset.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

const fs::path kFixtures = fs::path(GLADIUS_TEST_DATA_DIR) / "minari";

// Minari's own reading of cartpole-tiny-v0 (written beside it by the fixture script), flattened
// here without gladius's reader.
struct Expected {
  Dataset data;
  std::int64_t episodes = 0;
};

Expected expected_cartpole() {
  std::ifstream in(kFixtures / "cartpole-tiny-v0.expected.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  Expected out;
  out.data.obs_dim = j["obs_dim"];
  out.data.num_actions = j["num_actions"];
  for (const auto& ep : j["episodes"]) {
    const auto& rows = ep["observations"];
    for (std::size_t t = 0; t + 1 < rows.size(); ++t) {
      for (double v : rows[t]) out.data.obs.push_back(static_cast<float>(v));
      for (double v : rows[t + 1]) out.data.next_obs.push_back(static_cast<float>(v));
      out.data.action.push_back(ep["actions"][t].get<std::int32_t>());
      out.data.reward.push_back(static_cast<float>(ep["rewards"][t].get<double>()));
      out.data.terminated.push_back(ep["terminations"][t].get<std::uint8_t>());
      out.data.truncated.push_back(ep["truncations"][t].get<std::uint8_t>());
    }
    ++out.episodes;
  }
  return out;
}

void expect_same(const Dataset& a, const Dataset& b) {
  EXPECT_EQ(a.obs_dim, b.obs_dim);
  EXPECT_EQ(a.num_actions, b.num_actions);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.next_obs, b.next_obs);
  EXPECT_EQ(a.action, b.action);
  EXPECT_EQ(a.reward, b.reward);
  EXPECT_EQ(a.terminated, b.terminated);
  EXPECT_EQ(a.truncated, b.truncated);
}

TEST(LoadMinari, ReadsWhatMinariWroteExactly) {
  const Expected expected = expected_cartpole();
  MinariMetadata meta;
  const Dataset d = load_minari(kFixtures / "cartpole-tiny-v0", &meta);
  ASSERT_EQ(d.size(), 27);
  expect_same(d, expected.data);
  // The fixture ends one episode by termination and one by truncation; both flags survive.
  EXPECT_EQ(d.terminated[7], 1);
  EXPECT_EQ(d.truncated[17], 1);
  EXPECT_EQ(d.terminated[17], 0);

  EXPECT_EQ(meta.dataset_id, "gladius/cartpole-tiny-v0");
  EXPECT_EQ(meta.env_id, "CartPole-v1");
  EXPECT_EQ(meta.obs_dim, 4);
  EXPECT_EQ(meta.num_actions, 2);
  EXPECT_EQ(meta.total_episodes, expected.episodes);
  EXPECT_EQ(meta.total_steps, 27);
  EXPECT_DOUBLE_EQ(meta.mean_episode_return, 27.0 / 3.0);
  // Box bounds, including the Infinity tokens Python's json writes.
  ASSERT_EQ(meta.obs_low.size(), 4u);
  ASSERT_EQ(meta.obs_high.size(), 4u);
  EXPECT_EQ(meta.obs_high[0], static_cast<double>(4.8f));
  EXPECT_EQ(meta.obs_low[1], -std::numeric_limits<double>::infinity());
  EXPECT_EQ(meta.obs_high[3], std::numeric_limits<double>::infinity());
}

TEST(LoadMinari, AcceptsTheFolderItsDataFolderOrTheFile) {
  const fs::path root = kFixtures / "cartpole-tiny-v0";
  const Dataset from_root = load_minari(root);
  expect_same(load_minari(root / "data"), from_root);
  expect_same(load_minari(root / "data" / "main_data.hdf5"), from_root);
  EXPECT_NO_THROW(from_root.validate("cartpole-tiny-v0"));
}

TEST(LoadMinari, ReadsMinari04RootAttributes) {
  MinariMetadata meta;
  const Dataset d = load_minari(kFixtures / "minari04-acrobot-tiny", &meta);
  EXPECT_EQ(meta.dataset_id, "gladius/acrobot-tiny-v0");
  EXPECT_EQ(meta.env_id, "Acrobot-v1");
  EXPECT_EQ(meta.obs_dim, 6);
  EXPECT_EQ(meta.num_actions, 3);
  EXPECT_EQ(meta.total_episodes, 2);
  EXPECT_EQ(meta.total_steps, 5);
  ASSERT_EQ(meta.obs_high.size(), 6u);
  EXPECT_EQ(meta.obs_high[4], 12.566370964050293);  // float32(4 pi), as gymnasium has it

  ASSERT_EQ(d.size(), 5);
  const std::vector<float> obs = {1.0f,   0.0f,   1.0f,  0.0f,    0.5f,   -0.5f,  // episode 0
                                  0.75f,  0.25f,  1.0f,  -0.125f, 1.5f,   -2.0f,  //
                                  0.0f,   1.0f,   0.0f,  1.0f,    -0.25f, 0.25f,  // episode 1
                                  0.125f, 0.875f, 0.25f, 0.75f,   -1.25f, 1.25f,  //
                                  0.25f,  0.75f,  0.5f,  0.5f,    -2.25f, 2.25f};
  const std::vector<float> next_obs = {0.75f,  0.25f,  1.0f,   -0.125f, 1.5f,   -2.0f,  //
                                       0.5f,   0.5f,   0.875f, -0.25f,  2.5f,   -3.5f,  //
                                       0.125f, 0.875f, 0.25f,  0.75f,   -1.25f, 1.25f,  //
                                       0.25f,  0.75f,  0.5f,   0.5f,    -2.25f, 2.25f,  //
                                       0.375f, 0.625f, 0.75f,  0.25f,   -3.25f, 3.25f};
  EXPECT_EQ(d.obs, obs);
  EXPECT_EQ(d.next_obs, next_obs);
  EXPECT_EQ(d.action, (std::vector<std::int32_t>{0, 2, 1, 1, 2}));
  EXPECT_EQ(d.reward, (std::vector<float>{-1, -1, -1, -1, 0}));
  EXPECT_EQ(d.terminated, (std::vector<std::uint8_t>{0, 0, 0, 0, 1}));
  EXPECT_EQ(d.truncated, (std::vector<std::uint8_t>{0, 1, 0, 0, 0}));
}

TEST(LoadMinari, ConvertsFloat64ObservationsAndOtherIntegerWidths) {
  // lenient-dtypes: float64 observations (base + 0.1), int32 actions, float32 rewards, uint8
  // flags; the same episodes as the bad-* fixtures before their defect.
  const Dataset d = load_minari(kFixtures / "lenient-dtypes");
  const int steps[] = {3, 4, 2};
  std::size_t row = 0;
  for (int e = 0; e < 3; ++e) {
    for (int t = 0; t < steps[e]; ++t, ++row) {
      for (int k = 0; k < 4; ++k) {
        const double base = e + 0.5 * t + 0.125 * k;
        EXPECT_EQ(d.obs[row * 4 + static_cast<std::size_t>(k)], static_cast<float>(base + 0.1));
        EXPECT_EQ(d.next_obs[row * 4 + static_cast<std::size_t>(k)],
                  static_cast<float>(base + 0.5 + 0.1));
      }
      EXPECT_EQ(d.action[row], (e + t) % 2);
      EXPECT_EQ(d.reward[row], static_cast<float>(1.0 + 0.25 * t));
      const bool last = t == steps[e] - 1;
      EXPECT_EQ(d.terminated[row], last && e != 1 ? 1 : 0);
      EXPECT_EQ(d.truncated[row], last && e == 1 ? 1 : 0);
    }
  }
  EXPECT_EQ(row, 9u);
  EXPECT_EQ(d.size(), 9);
}

struct BadCase {
  const char* fixture;
  std::vector<const char*> message_parts;
};

void PrintTo(const BadCase& c, std::ostream* os) {
  *os << c.fixture;
}

class LoadMinariDefect : public ::testing::TestWithParam<BadCase> {};

// An episode's total_steps attribute is not read: its arrays give its length, and looking an
// attribute up in a corrupt group header makes HDF5 1.10.8 read out of bounds (the loader's
// comment in host/data/minari_reader.cpp). A wrong one changes nothing.
TEST(LoadMinari, AnEpisodesTotalStepsAttributeIsNotRead) {
  const Dataset d = load_minari(kFixtures / "bad-total-steps-attr");
  EXPECT_GT(d.size(), 0);
  EXPECT_EQ(d.obs.size(), static_cast<std::size_t>(d.size()) * d.obs_dim);
}

TEST_P(LoadMinariDefect, FailsWithAMessageNamingFileEpisodeFieldAndRow) {
  const BadCase& c = GetParam();
  std::string message;
  ::testing::internal::CaptureStderr();
  try {
    load_minari(kFixtures / c.fixture);
    ADD_FAILURE() << c.fixture << " loaded without error";
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  // gladius reports through the exception only; HDF5's error stack must not leak to stderr.
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  EXPECT_THAT(message, HasSubstr(c.fixture)) << "the message must name the file";
  for (const char* part : c.message_parts) EXPECT_THAT(message, HasSubstr(part));
}

const char* const kMain = "data/main_data.hdf5";
const char* const kMeta = "data/metadata.json";

INSTANTIATE_TEST_SUITE_P(
    Fixtures, LoadMinariDefect,
    ::testing::Values(
        BadCase{"bad-missing-field", {kMain, "episode_1/rewards", "is missing"}},
        BadCase{"bad-obs-dtype", {kMain, "episode_0/observations", "dtype int64", "float32"}},
        BadCase{"bad-action-dtype", {kMain, "episode_1/actions", "dtype float32", "integers"}},
        BadCase{"bad-flag-dtype", {kMain, "episode_2/terminations", "dtype float64", "bool"}},
        BadCase{"bad-obs-shape", {kMain, "episode_1/observations", "shape (5, 3)", "[4]"}},
        BadCase{"bad-actions-2d", {kMain, "episode_0/actions", "shape (3, 1)", "(T,)"}},
        BadCase{"bad-obs-nan", {kMain, "episode_2/observations row 1 column 3", "nan", "finite"}},
        BadCase{"bad-reward-inf", {kMain, "episode_0/rewards row 1", "inf", "not finite"}},
        BadCase{"bad-action-range",
                {"data/main_data.hdf5: episode_1/actions row 2: action 5 is outside [0, 2) (the "
                 "action space is Discrete(2))"}},
        BadCase{"bad-action-negative", {kMain, "episode_2/actions row 0", "action -1"}},
        BadCase{"bad-flag-value", {kMain, "episode_0/truncations row 1", "value 2"}},
        BadCase{"bad-obs-rows",
                {kMain, "episode_1/observations", "has 4 rows but actions has 4", "T + 1 = 5"}},
        BadCase{"bad-rewards-rows", {kMain, "episode_2/rewards", "has 1 rows but actions has 2"}},
        BadCase{"bad-no-episodes", {kMain, "holds no episodes"}},
        BadCase{"bad-zero-steps", {kMain, "hold no steps"}},
        BadCase{"bad-discrete-start", {kMeta, "action_space", "start=1", "start=0"}},
        BadCase{"bad-box-2d", {kMeta, "observation_space", "[2,2]", "not 1-D"}},
        BadCase{"bad-action-space-box", {kMeta, "action_space", "Box space", "Discrete"}},
        BadCase{"bad-total-episodes", {kMeta, "total_episodes", "is 4", "holds 3 episodes"}},
        BadCase{"bad-no-metadata", {kMain, "no metadata.json", "Minari 0.4"}},
        BadCase{"bad-not-hdf5", {kMain, "not an HDF5 file"}},
        BadCase{"bad-metadata-json", {kMeta, "not valid JSON"}}),
    [](const ::testing::TestParamInfo<BadCase>& param_info) {
      std::string name = param_info.param.fixture;
      for (char& ch : name) {
        if (ch == '-') ch = '_';
      }
      return name;
    });

TEST(LoadMinari, ExplainsAPathWithoutADataset) {
  try {
    load_minari(kFixtures / "no-such-dataset");
    ADD_FAILURE() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(std::string(e.what()),
                AllOf(HasSubstr("no-such-dataset"), HasSubstr("does not exist")));
  }
  try {
    load_minari(kFixtures);  // a folder, but not a dataset
    ADD_FAILURE() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr("holds no main_data.hdf5"));
  }
}

}  // namespace
}  // namespace gladius
