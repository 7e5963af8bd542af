// What makes a gladius-written dataset one that minari reads as its own: metadata.json in
// Python's json spelling with Minari's keys in Minari's order, each episode's seed attribute and
// infos group; dataset ids and the datasets folder as minari resolves them; and the messages
// for observation spaces gladius cannot train on, saying how to make them a flat Box.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gladius/dataset.hpp"
#include "host/data/minari_spaces.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

fs::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir =
      fs::path(::testing::TempDir()) /
      ("gladius_layout_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Two CartPole-shaped episodes, the second seeded above INT64_MAX.
std::vector<Episode> seeded_episodes() {
  std::vector<Episode> episodes(2);
  for (std::size_t e = 0; e < episodes.size(); ++e) {
    Episode& ep = episodes[e];
    ep.observations.assign(4 * 3, 0.5f);
    ep.actions = {0, 1};
    ep.rewards = {1.0, 1.0};
    ep.terminations = {0, 1};
    ep.truncations = {0, 0};
  }
  episodes[0].seed = 42;
  episodes[1].seed = std::numeric_limits<std::uint64_t>::max();
  return episodes;
}

MinariMetadata described_metadata() {
  MinariMetadata meta;
  meta.dataset_id = "gladius/cartpole/layout-v0";
  meta.env_id = "CartPole-v1";
  meta.obs_dim = 4;
  meta.num_actions = 2;
  meta.obs_low = {-4.800000190734863, -std::numeric_limits<double>::infinity(),
                  -0.41887903213500977, -std::numeric_limits<double>::infinity()};
  meta.obs_high = {4.800000190734863, std::numeric_limits<double>::infinity(), 0.41887903213500977,
                   std::numeric_limits<double>::infinity()};
  meta.algorithm_name = "random";
  meta.author = {"Ada", "Bo"};
  meta.author_email = {"ada@example.invalid"};
  meta.code_permalink = "https://example.invalid/code";
  meta.description = "Caf\xc3\xa9 data";  // non-ASCII: Python escapes it
  return meta;
}

TEST(MinariLayout, MetadataJsonReadsAsMinarisOwn) {
  const fs::path dir = scratch_dir();
  save_minari(dir, seeded_episodes(), described_metadata());
  const std::string text = read_text(dir / "data" / "metadata.json");
  // Python's json.dump: one line, ", " and ": " separators, Minari's keys in its order.
  EXPECT_EQ(text.find('\n'), std::string::npos);
  const std::vector<std::string> keys = {"\"total_episodes\": 2",
                                         "\"total_steps\": 4",
                                         "\"data_format\": \"hdf5\"",
                                         "\"jpeg_encoding\": true",
                                         "\"observation_space\": ",
                                         "\"action_space\": ",
                                         "\"env_spec\": ",
                                         "\"dataset_id\": \"gladius/cartpole/layout-v0\"",
                                         "\"code_permalink\": \"https://example.invalid/code\"",
                                         "\"author\": [\"Ada\", \"Bo\"]",
                                         "\"author_email\": [\"ada@example.invalid\"]",
                                         "\"algorithm_name\": \"random\"",
                                         "\"description\": \"Caf\\u00e9 data\"",
                                         "\"minari_version\": \"0.5.4\"",
                                         "\"dataset_size\": ",
                                         "\"mean_episode_return\": 2.0"};
  std::size_t at = 0;
  for (const std::string& key : keys) {
    const std::size_t found = text.find(key, at);
    ASSERT_NE(found, std::string::npos) << key << " (in order) in " << text;
    at = found + key.size();
  }
  EXPECT_EQ(text.rfind("{\"total_episodes\": 2, ", 0), 0u);
  EXPECT_THAT(text, HasSubstr("\\\"low\\\": [-4.800000190734863, -Infinity, -0.41887903213500977, "
                              "-Infinity]"));
}

TEST(MinariLayout, OptionalMetadataIsLeftOutWhenNotGiven) {
  const fs::path dir = scratch_dir();
  MinariMetadata meta = described_metadata();
  meta.algorithm_name.clear();
  meta.author.clear();
  meta.author_email.clear();
  meta.code_permalink.clear();
  meta.description.clear();
  save_minari(dir, seeded_episodes(), meta);
  const nlohmann::json j = nlohmann::json::parse(read_text(dir / "data" / "metadata.json"));
  for (const char* key :
       {"algorithm_name", "author", "author_email", "code_permalink", "description"}) {
    EXPECT_FALSE(j.contains(key)) << key;
  }
}

// The HDF5 side, as HDF5Storage.update_episodes writes it: the seed attribute (int64, or
// uint64 above INT64_MAX as h5py writes such an int) and an empty infos group.
TEST(MinariLayout, EpisodesCarrySeedsAndInfos) {
  const fs::path dir = scratch_dir();
  std::vector<Episode> episodes = seeded_episodes();
  episodes.push_back(episodes[0]);
  episodes.back().seed.reset();
  save_minari(dir, episodes, described_metadata());
  const hid_t file =
      H5Fopen((dir / "data" / "main_data.hdf5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const std::vector<std::optional<std::uint64_t>> seeds = {
      42, std::numeric_limits<std::uint64_t>::max(), std::nullopt};
  for (std::size_t e = 0; e < seeds.size(); ++e) {
    const std::string name = "episode_" + std::to_string(e);
    const hid_t group = H5Gopen2(file, name.c_str(), H5P_DEFAULT);
    ASSERT_GE(group, 0) << name;
    ASSERT_EQ(H5Aexists(group, "seed") > 0, seeds[e].has_value()) << name;
    if (seeds[e]) {
      const hid_t attr = H5Aopen(group, "seed", H5P_DEFAULT);
      const hid_t type = H5Aget_type(attr);
      EXPECT_EQ(H5Tget_size(type), 8u);
      EXPECT_EQ(H5Tget_sign(type), e == 1 ? H5T_SGN_NONE : H5T_SGN_2);
      std::uint64_t value = 0;
      H5Aread(attr, H5T_NATIVE_UINT64, &value);
      EXPECT_EQ(value, *seeds[e]) << name;
      H5Tclose(type);
      H5Aclose(attr);
    }
    const hid_t infos = H5Gopen2(group, "infos", H5P_DEFAULT);
    ASSERT_GE(infos, 0) << name << "/infos";
    EXPECT_EQ(H5Iget_type(infos), H5I_GROUP);
    H5G_info_t members;
    H5Gget_info(infos, &members);
    EXPECT_EQ(members.nlinks, 0u) << "the ported environments return empty info dicts";
    H5Gclose(infos);
    H5Gclose(group);
  }
  H5Fclose(file);
  // And gladius reads its own file back.
  EXPECT_EQ(load_minari(dir).size(), 6);
}

TEST(MinariLayout, PythonJsonDumps) {
  nlohmann::ordered_json j;
  j["b"] = 1;
  j["a"] = {0.1, -0.0, 1e-5, 1e16, 3.0};
  j["s"] = "\xc3\xa9\"";
  j["n"] = nullptr;
  j["t"] = true;
  j["o"] = nlohmann::ordered_json::object();
  EXPECT_EQ(data_detail::python_json_dumps(j),
            "{\"b\": 1, \"a\": [0.1, -0.0, 1e-05, 1e+16, 3.0], \"s\": \"\\u00e9\\\"\", "
            "\"n\": null, \"t\": true, \"o\": {}}");
}

TEST(MinariLayout, DatasetIds) {
  for (const char* good : {"cartpole-v0", "gladius/cartpole/ppo-mixed-v0", "a_b/c-d-v12"}) {
    EXPECT_NO_THROW(check_minari_dataset_id(good)) << good;
  }
  for (const char* bad : {"", "cartpole", "gladius//x-v0", "/abs/x-v0", "../x-v0", "a b-v0", "x-v",
                          "-v0", "gladius/-v0", "x-v0/"}) {
    EXPECT_THROW(check_minari_dataset_id(bad), std::invalid_argument) << bad;
  }
}

// Sets an environment variable for one test, restoring it after.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::optional<std::string>& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value) {
      ::setenv(name, value->c_str(), 1);
    } else {
      ::unsetenv(name);
    }
  }
  ~ScopedEnv() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(MinariLayout, DatasetsFolderAsMinariResolvesIt) {
  {
    const ScopedEnv path("MINARI_DATASETS_PATH", "/somewhere/datasets");
    EXPECT_EQ(minari_datasets_path(), fs::path("/somewhere/datasets"));
  }
  const ScopedEnv path("MINARI_DATASETS_PATH", std::nullopt);
  {
    const ScopedEnv home("HOME", "/home/someone");
    EXPECT_EQ(minari_datasets_path(), fs::path("/home/someone/.minari/datasets"));
  }
  const ScopedEnv home("HOME", std::nullopt);
  EXPECT_THROW(minari_datasets_path(), std::runtime_error);
}

TEST(MinariLayout, ResolvesPathsThenIds) {
  const fs::path root = scratch_dir();
  const ScopedEnv path("MINARI_DATASETS_PATH", root.string());
  const std::string id = "gladius/cartpole/layout-v0";
  save_minari(root / id, seeded_episodes(), described_metadata());
  write_minari_namespaces(root, id);
  EXPECT_EQ(read_text(root / "gladius" / "namespace_metadata.json"), "{}");
  EXPECT_EQ(read_text(root / "gladius" / "cartpole" / "namespace_metadata.json"), "{}");
  EXPECT_FALSE(fs::exists(root / id / "namespace_metadata.json"));

  EXPECT_EQ(resolve_minari_dataset(id), root / id);
  // A path that exists wins over an id.
  const fs::path folder = root / "plain";
  save_minari(folder, seeded_episodes(), described_metadata());
  EXPECT_EQ(resolve_minari_dataset(folder.string()), folder);
  // Neither: both places named.
  try {
    resolve_minari_dataset("gladius/cartpole/absent-v0");
    ADD_FAILURE() << "expected a refusal";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("is not a file or folder"),
                                HasSubstr((root / "gladius/cartpole/absent-v0/data").string()),
                                HasSubstr("MINARI_DATASETS_PATH")));
  }
  EXPECT_THAT([] { resolve_minari_dataset("no/such/folder"); },
              ::testing::ThrowsMessage<std::runtime_error>(AllOf(
                  HasSubstr("is not a file or folder"), HasSubstr("nor a Minari dataset id"))));
}

// Observation spaces gladius cannot train on are refused with the way to flatten them.
TEST(MinariLayout, NonBoxObservationSpacesSayHowToFlatten) {
  const std::string origin = "data/metadata.json: observation_space";
  auto message = [&](const std::string& space) {
    try {
      data_detail::parse_box_space(space, origin);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_THAT(message(R"({"type": "Discrete", "dtype": "int64", "start": 0, "n": 16})"),
              AllOf(HasSubstr("Discrete(16)"), HasSubstr("one-hot"),
                    HasSubstr("gymnasium.spaces.flatten"), HasSubstr("Box(0, 1, (16,), float32)")));
  EXPECT_THAT(message(R"({"type": "Dict", "subspaces": {"a": {"type": "Box", "dtype": "float32",)"
                      R"( "shape": [2], "low": [0, 0], "high": [1, 1]}}})"),
              AllOf(HasSubstr("Dict space"), HasSubstr("gymnasium.spaces.flatten(space, obs)"),
                    HasSubstr("flatten_space")));
  EXPECT_THAT(message(R"({"type": "Tuple", "subspaces": []})"),
              AllOf(HasSubstr("Tuple space"), HasSubstr("flatten")));
  EXPECT_THAT(message(R"({"type": "MultiDiscrete", "nvec": [2, 3]})"),
              AllOf(HasSubstr("MultiDiscrete"), HasSubstr("one-hot per component")));
  EXPECT_THAT(message(R"({"type": "Box", "dtype": "float32", "shape": [2, 2]})"),
              AllOf(HasSubstr("not 1-D"), HasSubstr("reshape")));
}

}  // namespace
}  // namespace gladius
