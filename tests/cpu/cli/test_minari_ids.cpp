// `gladius collect --dataset-id` writes into the Minari datasets folder as minari itself would
// (the environment's spaces, seeds, the metadata `minari show` displays, namespaces), and
// `gladius train` and `gladius sweep` find a dataset by its id as well as by its path.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gladius/collection.hpp"
#include "gladius/dataset.hpp"
#include "gladius/evaluation.hpp"
#include "tests/cpu/cli/cli_runner.hpp"

namespace gladius {
namespace {

using test::CliResult;
using test::quoted;
using test::run_cli;
using test::ScratchDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

class MinariIds : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = std::make_unique<ScratchDir>(
        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(datasets());
  }
  const fs::path& dir() const { return scratch_->path(); }
  fs::path datasets() const { return dir() / "minari-datasets"; }
  // The driver with MINARI_DATASETS_PATH pointing into this test's folder.
  CliResult run(const std::string& args) {
    return run_cli(args, dir(), "env MINARI_DATASETS_PATH=" + quoted(datasets()));
  }
  nlohmann::json metadata(const std::string& id) const {
    return nlohmann::json::parse(test::read_text(datasets() / id / "data" / "metadata.json"));
  }

  std::unique_ptr<ScratchDir> scratch_;
};

std::vector<std::int64_t> episode_seeds(const fs::path& hdf5, std::size_t episodes) {
  std::vector<std::int64_t> seeds;
  const hid_t file = H5Fopen(hdf5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  for (std::size_t e = 0; e < episodes; ++e) {
    const std::string name = "episode_" + std::to_string(e);
    const hid_t group = H5Gopen2(file, name.c_str(), H5P_DEFAULT);
    std::int64_t seed = -1;
    const hid_t attr = H5Aopen(group, "seed", H5P_DEFAULT);
    H5Aread(attr, H5T_NATIVE_INT64, &seed);
    H5Aclose(attr);
    H5Gclose(group);
    seeds.push_back(seed);
  }
  H5Fclose(file);
  return seeds;
}

TEST_F(MinariIds, CollectPlacesTheDatasetUnderItsId) {
  const std::string id = "gladius/cartpole/heuristic-test-v0";
  const CliResult r =
      run("collect --env CartPole-v1 --behavior heuristic:0.5 --transitions 300 "
          "--random-transitions 200 --seed 9 --dataset-id " +
          id + " --author Ada --author-email ada@example.invalid --code-permalink " +
          "https://example.invalid/gladius");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path folder = datasets() / id;
  ASSERT_TRUE(fs::exists(folder / "data" / "main_data.hdf5"));
  EXPECT_TRUE(fs::exists(datasets() / "gladius" / "namespace_metadata.json"));
  EXPECT_TRUE(fs::exists(datasets() / "gladius" / "cartpole" / "namespace_metadata.json"));

  const nlohmann::json meta = metadata(id);
  EXPECT_EQ(meta.at("dataset_id"), id);
  EXPECT_EQ(meta.at("author"), nlohmann::json::array({"Ada"}));
  EXPECT_EQ(meta.at("author_email"), nlohmann::json::array({"ada@example.invalid"}));
  EXPECT_EQ(meta.at("code_permalink"), "https://example.invalid/gladius");
  EXPECT_THAT(meta.at("algorithm_name").get<std::string>(),
              AllOf(HasSubstr("heuristic controller"), HasSubstr("0.5"), HasSubstr("random")));
  EXPECT_THAT(meta.at("description").get<std::string>(),
              AllOf(HasSubstr("CartPole-v1"), HasSubstr("300 from"), HasSubstr("200 from"),
                    HasSubstr("seed 9")));
  // The environment's real Box, as Gymnasium has it.
  EXPECT_EQ(meta.at("observation_space"),
            "{\"type\": \"Box\", \"dtype\": \"float32\", \"shape\": [4], \"low\": "
            "[-4.800000190734863, -Infinity, -0.41887903213500977, -Infinity], \"high\": "
            "[4.800000190734863, Infinity, 0.41887903213500977, Infinity]}");

  // Episode k of the whole dataset was reset with seed 9 + k, the random part continuing the
  // numbering, and says so.
  MinariMetadata read;
  const Dataset data = load_minari(folder, &read);
  EXPECT_EQ(data.size(), 500);
  const std::vector<std::int64_t> seeds = episode_seeds(
      folder / "data" / "main_data.hdf5", static_cast<std::size_t>(read.total_episodes));
  for (std::size_t k = 0; k < seeds.size(); ++k)
    EXPECT_EQ(seeds[k], 9 + static_cast<std::int64_t>(k));

  // train finds it by id; a missing id names both places looked in.
  const CliResult trained = run("train --dataset " + id + " --out " + quoted(dir() / "run") +
                                " --iters 4 --log-every 2 --hidden 8 --batch 16");
  ASSERT_EQ(trained.exit_code, 0) << trained.err;
  const auto record = nlohmann::json::parse(test::read_text(dir() / "run" / "run.json"));
  EXPECT_EQ(record.at("dataset"), id);
  EXPECT_EQ(record.at("run").at("dataset"), fs::absolute(folder).string());
  EXPECT_EQ(record.at("dataset_id"), id);

  const CliResult missing = run("train --dataset gladius/cartpole/absent-v0 --out " +
                                quoted(dir() / "run2") + " --iters 4");
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_EQ(missing.err_lines(), 1) << missing.err;
  EXPECT_THAT(missing.err,
              AllOf(HasSubstr("--dataset"), HasSubstr("is not a file or folder"),
                    HasSubstr((datasets() / "gladius/cartpole/absent-v0/data").string())));
  EXPECT_FALSE(fs::exists(dir() / "run2"));
}

TEST_F(MinariIds, DefaultIdsSayWhatTheDataIs) {
  struct Case {
    std::string args, id;
  };
  const std::vector<Case> cases = {
      {"--behavior random --transitions 50 --random-transitions 50", "gladius/cartpole/random-v0"},
      {"--behavior heuristic:0.2 --transitions 50 --random-transitions 0",
       "gladius/cartpole/heuristic-v0"},
      {"--behavior heuristic:0.2 --transitions 50 --random-transitions 50",
       "gladius/cartpole/heuristic-mixed-v0"},
  };
  for (const Case& c : cases) {
    const fs::path out = dir() / c.id;
    const CliResult r = run("collect --env CartPole-v1 " + c.args + " --out " + quoted(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(
        nlohmann::json::parse(test::read_text(out / "data" / "metadata.json")).at("dataset_id"),
        c.id)
        << c.args;
  }
  EXPECT_THAT(nlohmann::json::parse(
                  test::read_text(dir() / "gladius/cartpole/random-v0/data/metadata.json"))
                  .at("algorithm_name")
                  .get<std::string>(),
              HasSubstr("uniform random"));
}

TEST_F(MinariIds, CollectRefusesBadIdsAndMissingDestinations) {
  for (const std::string bad : {"no-version", "gladius//x-v0", "../up-v0"}) {
    const CliResult r =
        run("collect --env CartPole-v1 --behavior random --transitions 10 --random-transitions 0 "
            "--dataset-id '" +
            bad + "'");
    EXPECT_NE(r.exit_code, 0) << bad;
    EXPECT_EQ(r.err_lines(), 1) << r.err;
    EXPECT_THAT(r.err, AllOf(HasSubstr(bad), HasSubstr("not a Minari dataset id")));
  }
  const CliResult neither =
      run("collect --env CartPole-v1 --behavior random --transitions 10 --random-transitions 0");
  EXPECT_NE(neither.exit_code, 0);
  EXPECT_THAT(neither.err, AllOf(HasSubstr("--out"), HasSubstr("--dataset-id")));
  EXPECT_TRUE(fs::is_empty(datasets()));
}

// A sweep grid's [[dataset]] path may be an id of the datasets folder.
TEST_F(MinariIds, SweepReadsADatasetById) {
  const std::string id = "gladius/cartpole/random-v0";
  ASSERT_EQ(run("collect --env CartPole-v1 --behavior random --transitions 300 "
                "--random-transitions 0 --dataset-id " +
                id)
                .exit_code,
            0);
  const fs::path grid = dir() / "grid.toml";
  std::ofstream(grid) << "algo = \"off-gladius\"\nlr_q = [3.0e-4]\nlr_xi = [3.0e-3]\n"
                         "lambda = [1.0]\nseeds = 1\niterations = 4\nlog_every = 2\n"
                         "hidden = [8]\nbatch = 16\n[[dataset]]\nenv = \"none\"\npath = \"" +
                             id + "\"\n";
  const CliResult r = run("sweep --grid " + quoted(grid) + " --out " + quoted(dir() / "sweep"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir() / "sweep" / "results.csv"));
}

}  // namespace
}  // namespace gladius
