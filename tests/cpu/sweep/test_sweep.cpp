// gladius sweep / sweep-merge through the built driver: expansion, shards, packing, results.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cpu/cli/cli_runner.hpp"

namespace gladius::test {
namespace {

namespace fs = std::filesystem;

void write(const fs::path& file, const std::string& text) {
  std::ofstream(file) << text;
}

// The "run <id> group <g> <name>" lines of `gladius sweep --plan`.
struct PlannedRun {
  std::size_t id, group;
  std::string name;
};

std::vector<PlannedRun> plan(const fs::path& grid, const fs::path& dir, const std::string& extra) {
  const CliResult r = run_cli(
      "sweep --grid '" + grid.string() + "' --out '" + (dir / "o").string() + "' --plan " + extra,
      dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::vector<PlannedRun> runs;
  std::istringstream in(r.out);
  std::string word;
  for (std::string line; std::getline(in, line);) {
    std::istringstream l(line);
    PlannedRun p;
    if (l >> word && word == "run" && l >> p.id >> word >> p.group >> p.name) runs.push_back(p);
  }
  return runs;
}

const char* kDataset = "[[dataset]]\nenv = \"none\"\nname = \"tab\"\npath = \"tab\"\n";

// A tabular dataset beside the grid files (the grid's paths are relative to it).
class SweepTest : public ::testing::Test {
 protected:
  ScratchDir dir{::testing::UnitTest::GetInstance()->current_test_info()->name()};
  void SetUp() override {
    ASSERT_EQ(
        run_cli("tabular --out '" + (dir.path() / "tab").string() + "'", dir.path()).exit_code, 0);
  }
  fs::path grid(const std::string& name, const std::string& text) {
    const fs::path f = dir.path() / name;
    write(f, text + kDataset);
    return f;
  }
};

TEST_F(SweepTest, ExpandsInTheDocumentedOrder) {
  const auto g = grid("g.toml",
                      "algo = [\"off-gladius\", \"cql\"]\nlr_q = [1.0e-3, 2.0e-3]\n"
                      "lambda = [1.0, 0.5]\ncql_alpha = [1.0, 5.0]\nseeds = 2\n");
  const auto runs = plan(g, dir.path(), "");
  // Off-GLADIUS: 2 lr_q x 2 lambda x 2 seeds; CQL: 2 alpha x 2 lr_q x 2 seeds (no lr_xi, lambda).
  ASSERT_EQ(runs.size(), 16u);
  for (std::size_t i = 0; i < runs.size(); ++i) EXPECT_EQ(runs[i].id, i);
  EXPECT_EQ(runs[0].name, "tab/off-gladius/lr_q=0.001,lr_xi=0.003,lambda=1,seed=0");
  EXPECT_EQ(runs[1].name, "tab/off-gladius/lr_q=0.001,lr_xi=0.003,lambda=1,seed=1");
  EXPECT_EQ(runs[2].name, "tab/off-gladius/lr_q=0.001,lr_xi=0.003,lambda=0.5,seed=0");
  EXPECT_EQ(runs[4].name, "tab/off-gladius/lr_q=0.002,lr_xi=0.003,lambda=1,seed=0");
  EXPECT_EQ(runs[8].name, "tab/cql/cql_alpha=1,lr_q=0.001,seed=0");
  EXPECT_EQ(runs[15].name, "tab/cql/cql_alpha=5,lr_q=0.002,seed=1");
  // Packing: Off-GLADIUS in one trainer, CQL one trainer per cql_alpha.
  std::map<std::size_t, std::size_t> sizes;
  for (const auto& r : runs) ++sizes[r.group];
  EXPECT_EQ(sizes, (std::map<std::size_t, std::size_t>{{0, 8}, {1, 4}, {2, 4}}));
  EXPECT_EQ(runs[7].group, 0u);
  EXPECT_EQ(runs[11].group, 1u);
  EXPECT_EQ(runs[12].group, 2u);
}

TEST_F(SweepTest, ShardsCoverEveryRunExactlyOnce) {
  const std::vector<std::string> grids = {
      "algo = \"off-gladius\"\n",
      "algo = [\"off-gladius\", \"optidice\"]\nseeds = [3, 7, 9]\nlr_xi = [1.0e-3, 2.0e-3]\n",
      "algo = [\"cql\", \"off-gladius\"]\ncql_alpha = [1.0, 2.0, 4.0]\nseeds = 5\n"
      "lambda = [1.0, 2.0]\n"};
  for (std::size_t k = 0; k < grids.size(); ++k) {
    const auto g = grid("g" + std::to_string(k) + ".toml", grids[k]);
    const auto all = plan(g, dir.path(), "");
    ASSERT_FALSE(all.empty());
    for (std::size_t n = 1; n <= 7; ++n) {
      std::multiset<std::size_t> seen;
      for (std::size_t i = 0; i < n; ++i) {
        for (const auto& r :
             plan(g, dir.path(), "--shard " + std::to_string(i) + "/" + std::to_string(n))) {
          EXPECT_EQ(r.id % n, i);
          EXPECT_EQ(r.name, all[r.id].name);
          seen.insert(r.id);
        }
      }
      ASSERT_EQ(seen.size(), all.size()) << "grid " << k << ", N = " << n;
      for (std::size_t id = 0; id < all.size(); ++id) EXPECT_EQ(seen.count(id), 1u);
    }
  }
}

std::string sweep(const fs::path& g, const fs::path& out, const fs::path& scratch,
                  const std::string& extra) {
  const CliResult r =
      run_cli("sweep --grid '" + g.string() + "' --out '" + out.string() + "' " + extra, scratch);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.err;
}

TEST_F(SweepTest, ShardedAndMergedResultsEqualTheUnshardedOnesBitForBit) {
  const auto g = grid("g.toml",
                      "algo = [\"off-gladius\", \"cql\"]\nlr_q = [1.0e-3, 3.0e-3]\n"
                      "lambda = [1.0, 0.5]\nseeds = 2\niterations = 40\nbatch = 32\n"
                      "hidden = [8]\nlog_every = 10\n");
  const fs::path whole = dir.path() / "whole";
  sweep(g, whole, dir.path(), "");
  const std::string expected = read_text(whole / "results.csv");
  ASSERT_EQ(std::count(expected.begin(), expected.end(), '\n'), 1 + 12);
  for (int n : {2, 3}) {
    const fs::path out = dir.path() / ("n" + std::to_string(n));
    for (int i = 0; i < n; ++i)
      sweep(g, out, dir.path(), "--shard " + std::to_string(i) + "/" + std::to_string(n));
    ASSERT_EQ(run_cli("sweep-merge --out '" + out.string() + "'", dir.path()).exit_code, 0);
    EXPECT_EQ(read_text(out / "results.csv"), expected) << "N = " << n;
    for (int id = 0; id < 12; ++id) {
      const std::string curve = "curves/" + std::to_string(id) + ".csv";
      EXPECT_EQ(read_text(out / curve), read_text(whole / curve)) << curve << ", N = " << n;
    }
  }
}

// Evaluations on a host thread beside the training (--eval-overlap on, the default with CUDA)
// give the results and curves of evaluating in place, every evaluation in its row.
TEST_F(SweepTest, EvaluationBesideTheTrainingGivesTheSameResults) {
  ASSERT_EQ(run_cli("collect --env CartPole-v1 --behavior heuristic:0.3 --transitions 3000 "
                    "--random-transitions 1000 --out '" +
                        (dir.path() / "cp").string() + "'",
                    dir.path())
                .exit_code,
            0);
  const fs::path g = dir.path() / "cp.toml";
  write(g,
        "algo = [\"off-gladius\", \"cql\"]\nseeds = 2\niterations = 60\nbatch = 32\n"
        "hidden = [16]\nlog_every = 10\neval_every = 20\neval_episodes = 2\n"
        "[[dataset]]\nenv = \"CartPole-v1\"\nname = \"cp\"\npath = \"cp\"\n");
  const fs::path in_place = dir.path() / "in_place", beside = dir.path() / "beside";
  sweep(g, in_place, dir.path(), "--eval-overlap off");
  sweep(g, beside, dir.path(), "--eval-overlap on");
  EXPECT_EQ(read_text(beside / "results.csv"), read_text(in_place / "results.csv"));
  for (int id = 0; id < 4; ++id) {
    const std::string curve = "curves/" + std::to_string(id) + ".csv";
    const std::string text = read_text(in_place / curve);
    EXPECT_EQ(read_text(beside / curve), text) << curve;
    // Six rows after the header; iterations 20, 40 and 60 carry an eval_return.
    std::istringstream in(text);
    std::string line;
    std::getline(in, line);
    int rows = 0, evaluated = 0;
    while (std::getline(in, line)) {
      ++rows;
      evaluated += line.back() != ',';
    }
    EXPECT_EQ(rows, 6) << curve;
    EXPECT_EQ(evaluated, 3) << curve;
  }
}

TEST_F(SweepTest, EmptyShardsWriteAHeaderAndMergeRefusesGaps) {
  const auto g = grid("g.toml",
                      "algo = \"off-gladius\"\nseeds = 2\niterations = 5\nbatch = 8\n"
                      "hidden = [4]\nlog_every = 5\n");
  const fs::path out = dir.path() / "o";
  sweep(g, out, dir.path(), "--shard 3/4");
  const std::string empty = read_text(out / "results-shard-3-of-4.csv");
  EXPECT_EQ(std::count(empty.begin(), empty.end(), '\n'), 1);
  EXPECT_EQ(empty.rfind("id,name,", 0), 0u);
  sweep(g, out, dir.path(), "--shard 0/4");
  sweep(g, out, dir.path(), "--shard 2/4");
  CliResult r = run_cli("sweep-merge --out '" + out.string() + "'", dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_NE(r.err.find("shard 1/4 is missing"), std::string::npos) << r.err;
  sweep(g, out, dir.path(), "--shard 1/4");
  EXPECT_EQ(run_cli("sweep-merge --out '" + out.string() + "'", dir.path()).exit_code, 0);
  // A row copied into another shard's table is a duplicate id.
  const std::string shard0 = read_text(out / "results-shard-0-of-4.csv");
  write(out / "results-shard-2-of-4.csv", shard0);
  r = run_cli("sweep-merge --out '" + out.string() + "'", dir.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("run id 0 appears in both"), std::string::npos) << r.err;
}

TEST_F(SweepTest, BadGridsAreRefusedWithOneLineNamingFileAndKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"algo = \"off-gladius\"\nlr_qq = [1.0]\n", "unknown key 'lr_qq'"},
      {"algo = \"off-gladius\"\nlr_q = []\n", "key 'lr_q' is an empty list"},
      {"algo = \"sac\"\n", "key 'algo' holds 'sac'"},
      {"algo = \"off-gladius\"\nlambda = [-1.0]\n", "key 'lambda'"},
      {"algo = \"off-gladius\"\nseeds = 0\n", "key 'seeds'"},
      {"algo = \"off-gladius\"\ncql_alpha = [1.0]\n", "key 'cql_alpha' needs algo"},
      {"algo = \"off-gladius\"\niterations = 0\n", "key 'iterations'"},
      {"algo = \"off-gladius\"\nlr_q = [3e-4, 1e-3]\n", "decimal point"},
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const auto g = grid("bad" + std::to_string(k) + ".toml", cases[k].first);
    const CliResult r =
        run_cli("sweep --grid '" + g.string() + "' --out '" + (dir.path() / "o").string() + "'",
                dir.path());
    EXPECT_NE(r.exit_code, 0) << cases[k].first;
    EXPECT_EQ(r.err_lines(), 1) << r.err;
    EXPECT_NE(r.err.find("bad" + std::to_string(k) + ".toml"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(cases[k].second), std::string::npos) << r.err;
  }
  const CliResult shard = run_cli(
      "sweep --grid '" + grid("ok.toml", "algo = \"cql\"\n").string() + "' --out o --shard 2/2",
      dir.path());
  EXPECT_NE(shard.exit_code, 0);
  EXPECT_EQ(shard.err_lines(), 1) << shard.err;
  // Under MPI the rank picks the shard: both together are refused before MPI starts.
  const CliResult both = run_cli("sweep --grid '" + grid("ok2.toml", "algo = \"cql\"\n").string() +
                                     "' --out o --mpi --shard 0/2",
                                 dir.path());
  EXPECT_NE(both.exit_code, 0);
  EXPECT_EQ(both.err_lines(), 1) << both.err;
  EXPECT_NE(both.err.find("--mpi and --shard"), std::string::npos) << both.err;
}

}  // namespace
}  // namespace gladius::test
