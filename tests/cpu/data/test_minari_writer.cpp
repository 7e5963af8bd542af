// save_minari: bit-exact round trips through load_minari, and files shaped as minari writes them.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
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
using ::testing::StartsWith;

const fs::path kFixtures = fs::path(GLADIUS_TEST_DATA_DIR) / "minari";

// A fresh, empty folder per test.
fs::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir =
      fs::path(::testing::TempDir()) /
      ("gladius_minari_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Twelve episodes (so episode_10 and episode_11 test numeric ordering), one of them empty, with
// values that survive only a bit-exact path: random mantissas, -0, denormals, large magnitudes.
std::vector<Episode> awkward_episodes(int obs_dim, int num_actions) {
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::vector<Episode> episodes;
  for (int e = 0; e < 12; ++e) {
    const int steps = e == 5 ? 0 : 1 + (e * 7) % 6;
    Episode ep;
    for (int t = 0; t <= steps; ++t) {
      for (int k = 0; k < obs_dim; ++k) ep.observations.push_back(unit(rng) * std::ldexp(1.0f, e));
    }
    for (int t = 0; t < steps; ++t) {
      ep.actions.push_back(static_cast<std::int64_t>(rng() % static_cast<unsigned>(num_actions)));
      ep.rewards.push_back(static_cast<double>(unit(rng)) / 3.0 + 1e-9 * e);
      ep.terminations.push_back(t == steps - 1 && e % 2 == 0);
      ep.truncations.push_back(t == steps - 1 && e % 2 == 1);
    }
    episodes.push_back(std::move(ep));
  }
  episodes[0].observations[0] = -0.0f;
  episodes[0].observations[1] = std::numeric_limits<float>::denorm_min();
  episodes[1].observations[0] = std::numeric_limits<float>::max();
  return episodes;
}

MinariMetadata cartpole_metadata() {
  MinariMetadata meta;
  meta.dataset_id = "gladius/roundtrip-v0";
  meta.env_id = "CartPole-v1";
  meta.obs_dim = 4;
  meta.num_actions = 2;
  return meta;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

std::set<std::string> folder_entries(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.insert(entry.path().filename());
  return names;
}

TEST(SaveMinari, RoundTripIsBitExact) {
  const fs::path dir = scratch_dir();
  MinariMetadata meta = cartpole_metadata();
  meta.obs_low = {-4.8, -std::numeric_limits<double>::infinity(), -0.41887903213500977, -1e-300};
  meta.obs_high = {4.800000190734863, std::numeric_limits<double>::infinity(), 0.1, 1e300};
  const std::vector<Episode> episodes = awkward_episodes(4, 2);
  save_minari(dir, episodes, meta);

  MinariMetadata read_meta;
  const Dataset loaded = load_minari(dir, &read_meta);
  const Dataset expected = flatten_episodes(episodes, 4, 2);
  ASSERT_EQ(loaded.size(), expected.size());
  EXPECT_TRUE(same_bits(loaded.obs, expected.obs));
  EXPECT_TRUE(same_bits(loaded.next_obs, expected.next_obs));
  EXPECT_TRUE(same_bits(loaded.reward, expected.reward));
  EXPECT_EQ(loaded.action, expected.action);
  EXPECT_EQ(loaded.terminated, expected.terminated);
  EXPECT_EQ(loaded.truncated, expected.truncated);
  EXPECT_TRUE(std::signbit(loaded.obs[0]));

  EXPECT_EQ(read_meta.dataset_id, meta.dataset_id);
  EXPECT_EQ(read_meta.env_id, "CartPole-v1");
  EXPECT_EQ(read_meta.obs_dim, 4);
  EXPECT_EQ(read_meta.num_actions, 2);
  EXPECT_EQ(read_meta.total_episodes, 12);
  EXPECT_EQ(read_meta.total_steps, expected.size());
  EXPECT_TRUE(same_bits(read_meta.obs_low, meta.obs_low));
  EXPECT_TRUE(same_bits(read_meta.obs_high, meta.obs_high));
  // Only the published files remain: no temporaries.
  EXPECT_EQ(folder_entries(dir / "data"),
            (std::set<std::string>{"main_data.hdf5", "metadata.json"}));
}

TEST(SaveMinari, WritesMetadataJsonAsMinari05Does) {
  const fs::path dir = scratch_dir();
  MinariMetadata meta;
  load_minari(kFixtures / "cartpole-tiny-v0", &meta);
  const std::vector<Episode> episodes = awkward_episodes(4, 2);
  save_minari(dir, episodes, meta);

  const nlohmann::json ours = read_json(dir / "data" / "metadata.json");
  const nlohmann::json minaris = read_json(kFixtures / "cartpole-tiny-v0/data/metadata.json");
  // The serialised spaces are the very strings minari wrote (Infinity tokens, float repr).
  EXPECT_EQ(ours["observation_space"], minaris["observation_space"]);
  EXPECT_EQ(ours["action_space"], minaris["action_space"]);
  EXPECT_EQ(ours["dataset_id"], "gladius/cartpole-tiny-v0");
  EXPECT_EQ(ours["data_format"], "hdf5");
  EXPECT_THAT(ours["minari_version"].get<std::string>(), StartsWith("0.5."));
  EXPECT_EQ(ours["total_episodes"], 12);
  double return_sum = 0;
  std::int64_t steps = 0;
  for (const Episode& ep : episodes) {
    steps += ep.length();
    for (double r : ep.rewards) return_sum += r;
  }
  EXPECT_EQ(ours["total_steps"], steps);
  EXPECT_DOUBLE_EQ(ours["mean_episode_return"].get<double>(), return_sum / 12.0);
  // env_spec is an EnvSpec JSON string, as gymnasium's EnvSpec.from_json expects.
  ASSERT_TRUE(ours["env_spec"].is_string());
  const nlohmann::json spec = nlohmann::json::parse(ours["env_spec"].get<std::string>());
  EXPECT_EQ(spec["id"], "CartPole-v1");
  EXPECT_EQ(spec["entry_point"], "gymnasium.envs.classic_control.cartpole:CartPoleEnv");
  EXPECT_EQ(spec["additional_wrappers"], nlohmann::json::array());
}

TEST(SaveMinari, WritesNullEnvSpecWithoutAnEnvironment) {
  const fs::path dir = scratch_dir();
  MinariMetadata meta = cartpole_metadata();
  meta.env_id.clear();
  save_minari(dir, awkward_episodes(4, 2), meta);
  EXPECT_TRUE(read_json(dir / "data" / "metadata.json")["env_spec"].is_null());
  MinariMetadata read_meta;
  load_minari(dir, &read_meta);
  EXPECT_EQ(read_meta.env_id, "");
}

// The HDF5 objects as h5py/minari create them, checked through the C API.
TEST(SaveMinari, WritesH5pyCompatibleEpisodes) {
  const fs::path dir = scratch_dir();
  const std::vector<Episode> episodes = awkward_episodes(3, 5);
  MinariMetadata meta = cartpole_metadata();
  meta.obs_dim = 3;
  meta.num_actions = 5;
  save_minari(dir, episodes, meta);

  const std::string path = (dir / "data" / "main_data.hdf5").string();
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  EXPECT_EQ(H5Aexists(file, "total_steps"), 0) << "Minari 0.5 keeps no root attributes";

  const hid_t group = H5Gopen2(file, "episode_11", H5P_DEFAULT);
  ASSERT_GE(group, 0);
  for (const char* name : {"id", "total_steps"}) {
    const hid_t attr = H5Aopen(group, name, H5P_DEFAULT);
    ASSERT_GE(attr, 0) << name;
    const hid_t type = H5Aget_type(attr);
    EXPECT_EQ(H5Tget_class(type), H5T_INTEGER);
    EXPECT_EQ(H5Tget_size(type), 8u);
    std::int64_t value = -1;
    H5Aread(attr, H5T_NATIVE_INT64, &value);
    EXPECT_EQ(value, std::string(name) == "id" ? 11 : episodes[11].length()) << name;
    H5Tclose(type);
    H5Aclose(attr);
  }

  auto check_dataset = [&](const char* name, H5T_class_t cls, std::size_t bytes, int rank) {
    const hid_t dset = H5Dopen2(group, name, H5P_DEFAULT);
    ASSERT_GE(dset, 0) << name;
    const hid_t type = H5Dget_type(dset);
    EXPECT_EQ(H5Tget_class(type), cls) << name;
    EXPECT_EQ(H5Tget_size(type), bytes) << name;
    const hid_t space = H5Dget_space(dset);
    EXPECT_EQ(H5Sget_simple_extent_ndims(space), rank) << name;
    if (cls == H5T_ENUM) {
      // h5py's bool: FALSE = 0, TRUE = 1 over int8.
      ASSERT_EQ(H5Tget_nmembers(type), 2);
      const char* names[] = {"FALSE", "TRUE"};
      for (unsigned i = 0; i < 2; ++i) {
        char* member = H5Tget_member_name(type, i);
        EXPECT_STREQ(member, names[i]);
        H5free_memory(member);
        std::int8_t value = -1;
        H5Tget_member_value(type, i, &value);
        EXPECT_EQ(value, static_cast<std::int8_t>(i));
      }
      const hid_t base = H5Tget_super(type);
      EXPECT_EQ(H5Tget_sign(base), H5T_SGN_2);
      H5Tclose(base);
    }
    H5Sclose(space);
    H5Tclose(type);
    H5Dclose(dset);
  };
  check_dataset("observations", H5T_FLOAT, 4, 2);
  check_dataset("actions", H5T_INTEGER, 8, 1);
  check_dataset("rewards", H5T_FLOAT, 8, 1);
  check_dataset("terminations", H5T_ENUM, 1, 1);
  check_dataset("truncations", H5T_ENUM, 1, 1);
  H5Gclose(group);
  H5Fclose(file);
}

TEST(SaveMinari, ReplacesAnExistingDataset) {
  const fs::path dir = scratch_dir();
  const MinariMetadata meta = cartpole_metadata();
  save_minari(dir, awkward_episodes(4, 2), meta);
  std::vector<Episode> second = awkward_episodes(4, 2);
  second.resize(2);
  second[1].actions[0] = 1 - second[1].actions[0];
  save_minari(dir, second, meta);
  MinariMetadata read_meta;
  const Dataset loaded = load_minari(dir, &read_meta);
  EXPECT_EQ(read_meta.total_episodes, 2);
  EXPECT_EQ(loaded.action, flatten_episodes(second, 4, 2).action);
}

std::string save_error(const fs::path& dir, const std::vector<Episode>& episodes,
                       const MinariMetadata& meta) {
  ::testing::internal::CaptureStderr();
  std::string message;
  try {
    save_minari(dir, episodes, meta);
    ADD_FAILURE() << "expected save_minari to fail";
  } catch (const std::runtime_error& e) {
    message = e.what();
  }
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  return message;
}

TEST(SaveMinari, RejectsWhatLoadMinariWouldRejectAndWritesNothing) {
  const fs::path dir = scratch_dir();
  const MinariMetadata meta = cartpole_metadata();
  EXPECT_THAT(save_error(dir, {}, meta), HasSubstr("no episodes"));

  std::vector<Episode> episodes = awkward_episodes(4, 2);
  episodes[3].actions[1] = 2;
  EXPECT_THAT(save_error(dir, episodes, meta),
              AllOf(HasSubstr("episode 3"), HasSubstr("actions row 1"), HasSubstr("[0, 2)")));

  episodes = awkward_episodes(4, 2);
  episodes[2].observations.pop_back();
  EXPECT_THAT(save_error(dir, episodes, meta),
              AllOf(HasSubstr("episode 2"), HasSubstr("observations")));

  episodes = awkward_episodes(4, 2);
  episodes[4].rewards[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(save_error(dir, episodes, meta), AllOf(HasSubstr("episode 4"), HasSubstr("rewards")));

  MinariMetadata bad_bounds = meta;
  bad_bounds.obs_low = {0.0};
  EXPECT_THAT(save_error(dir, awkward_episodes(4, 2), bad_bounds), HasSubstr("obs_low"));

  EXPECT_FALSE(fs::exists(dir / "data" / "main_data.hdf5"));
  EXPECT_FALSE(fs::exists(dir / "data" / "metadata.json"));
}

TEST(SaveMinari, ReportsAnUnwritableTarget) {
  const fs::path dir = scratch_dir();
  const fs::path not_a_folder = dir / "plain-file";
  std::ofstream(not_a_folder) << "x";
  EXPECT_THAT(save_error(not_a_folder, awkward_episodes(4, 2), cartpole_metadata()),
              HasSubstr("plain-file"));
}

}  // namespace
}  // namespace gladius
