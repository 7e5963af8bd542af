// gladius reproduce through the built driver: the --quick experiment end to end (every output
// exists and parses, and the summary agrees with the curves it came from), --plot-only, and the
// refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cpu/cli/cli_runner.hpp"

namespace gladius::test {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, sep)) fields.push_back(field);
  if (!line.empty() && line.back() == sep) fields.emplace_back();
  return fields;
}

// A CSV file as its header and rows of fields; fails the test on a row of the wrong width.
struct Table {
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
};

Table read_table(const fs::path& file) {
  Table t;
  std::ifstream in(file);
  std::string line;
  EXPECT_TRUE(std::getline(in, line)) << file << " is empty";
  t.header = split(line, ',');
  while (std::getline(in, line)) {
    const auto fields = split(line, ',');
    EXPECT_EQ(fields.size(), t.header.size()) << file << ": " << line;
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < fields.size() && i < t.header.size(); ++i) {
      row[t.header[i]] = fields[i];
    }
    t.rows.push_back(row);
  }
  return t;
}

double number(const std::string& text) {
  std::size_t used = 0;
  const double v = std::stod(text, &used);
  EXPECT_EQ(used, text.size()) << "'" << text << "' is not a number";
  return v;
}

const std::vector<std::string> kEnvs = {"CartPole-v1", "Acrobot-v1", "LunarLander-v3"};
const std::vector<std::string> kAlgos = {"paper", "stable", "cql", "optidice"};
const std::map<std::string, double> kSolved = {
    {"CartPole-v1", 475}, {"Acrobot-v1", -100}, {"LunarLander-v3", 200}};

// The PNG signature, then the IHDR chunk's width and height (big-endian, bytes 16-23).
void expect_png(const fs::path& file) {
  ASSERT_TRUE(fs::exists(file)) << file;
  const std::string bytes = read_text(file);
  ASSERT_GT(bytes.size(), 20000u) << file << " is too small to hold three panels of curves";
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  auto be32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(bytes[at + i]);
    return v;
  };
  EXPECT_GT(be32(16), be32(20)) << "three panels side by side are wider than tall";
  EXPECT_GT(be32(20), 200u);
}

// Parsed by Python's XML parser; its root must be an <svg> element.
void expect_svg(const fs::path& file, const fs::path& scratch) {
  ASSERT_TRUE(fs::exists(file)) << file;
  const std::string command =
      "python3 -c \"import sys, xml.etree.ElementTree as ET; "
      "root = ET.parse(sys.argv[1]).getroot(); "
      "sys.exit(0 if root.tag.endswith('svg') and len(list(root.iter())) > 100 else 3)\" '" +
      file.string() + "' >'" + (scratch / "svg.out").string() + "' 2>&1";
  const int status = std::system(command.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << file << " does not parse as an SVG document: " << read_text(scratch / "svg.out");
}

TEST(Reproduce, QuickWritesEveryOutputAndTheyAgree) {
  ScratchDir scratch("reproduce-quick");
  const fs::path out = scratch.path() / "out";
  const CliResult r =
      run_cli("reproduce --quick --require-plots --out " + quoted(out), scratch.path());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  // The status line names the runs and their iterations.
  EXPECT_NE(r.out.find("finished LunarLander-v3/optidice"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("/400"), std::string::npos) << r.out;

  // Every run's log, and the record of what was run.
  const nlohmann::json record = nlohmann::json::parse(read_text(out / "reproduce.json"));
  EXPECT_EQ(record["seeds"], 2);
  EXPECT_EQ(record["backend"], "cpu");
  EXPECT_EQ(record["tasks"].size(), 3u * (2 + kAlgos.size()));
  for (const std::string& env : kEnvs) {
    for (const char* name : {"ppo", "collect", "paper", "stable", "cql", "optidice"}) {
      EXPECT_TRUE(fs::exists(out / env / (std::string(name) + ".log"))) << env << "/" << name;
    }
  }
  // The Off-GLADIUS entries ran their presets.
  EXPECT_NE(read_text(out / "CartPole-v1" / "stable.log").find("using the stable preset"),
            std::string::npos);

  // curves.csv: 12 runs x 2 seeds x evaluations at 100, 200, 300, 400.
  const Table curves = read_table(out / "curves.csv");
  EXPECT_EQ(curves.header,
            (std::vector<std::string>{"env", "algo", "seed", "iteration", "eval_return"}));
  EXPECT_EQ(curves.rows.size(), 12u * 2 * 4);
  // Per (env, algo, seed) its returns in iteration order.
  std::map<std::string, std::map<std::string, std::vector<std::pair<int, double>>>> by_run;
  for (const auto& row : curves.rows) {
    const int it = static_cast<int>(number(row.at("iteration")));
    EXPECT_TRUE(it == 100 || it == 200 || it == 300 || it == 400) << it;
    EXPECT_TRUE(row.at("seed") == "0" || row.at("seed") == "1") << row.at("seed");
    by_run[row.at("env") + "/" + row.at("algo")][row.at("seed")].emplace_back(
        it, number(row.at("eval_return")));
  }
  EXPECT_EQ(by_run.size(), 12u);

  // results.csv: one row per env and algorithm, in the order asked for, and its final return
  // recomputed here from curves.csv (the last 5 evaluations per seed: here all 4).
  const Table results = read_table(out / "results.csv");
  EXPECT_EQ(results.header, (std::vector<std::string>{
                                "env", "algo", "seeds", "final_return_mean", "final_return_std",
                                "best_mean_eval", "best_mean_eval_iteration", "dataset_mean_return",
                                "solved_threshold", "solved", "iterations", "wall_s"}));
  ASSERT_EQ(results.rows.size(), 12u);
  for (std::size_t i = 0; i < results.rows.size(); ++i) {
    const auto& row = results.rows[i];
    const std::string env = kEnvs[i / kAlgos.size()], algo = kAlgos[i % kAlgos.size()];
    EXPECT_EQ(row.at("env"), env);
    EXPECT_EQ(row.at("algo"), algo);
    EXPECT_EQ(row.at("seeds"), "2");
    EXPECT_EQ(row.at("iterations"), "400");
    EXPECT_EQ(number(row.at("solved_threshold")), kSolved.at(env));
    EXPECT_GT(number(row.at("wall_s")), 0.0);
    const nlohmann::json collection =
        nlohmann::json::parse(read_text(out / env / "data" / "collection.json"));
    EXPECT_DOUBLE_EQ(number(row.at("dataset_mean_return")),
                     collection["mean_episode_return"].get<double>());
    std::vector<double> finals;
    for (const auto& [seed, evals] : by_run[env + "/" + algo]) {
      ASSERT_EQ(evals.size(), 4u);
      double sum = 0;
      for (const auto& e : evals) sum += e.second;
      finals.push_back(sum / 4);
    }
    ASSERT_EQ(finals.size(), 2u);
    const double mean = (finals[0] + finals[1]) / 2;
    EXPECT_NEAR(number(row.at("final_return_mean")), mean, 1e-6 * (1 + std::abs(mean)));
    EXPECT_NEAR(number(row.at("final_return_std")), std::abs(finals[0] - finals[1]) / 2, 1e-6);
    EXPECT_EQ(row.at("solved"), mean >= kSolved.at(env) ? "yes" : "no");
    EXPECT_GE(number(row.at("best_mean_eval")), mean - 1e-9) << "the best is at least the mean";
  }

  // results.md: a table with one row per run.
  const std::string md = read_text(out / "results.md");
  EXPECT_NE(md.find("| env | algorithm | final return"), std::string::npos) << md;
  int table_rows = 0;
  for (const std::string& line : split(md, '\n')) {
    for (const std::string& env : kEnvs) table_rows += line.rfind("| " + env + " | ", 0) == 0;
  }
  EXPECT_EQ(table_rows, 12);

  expect_png(out / "curves.png");
  expect_svg(out / "curves.svg", scratch.path());
  EXPECT_TRUE(fs::exists(out / "plot_curves.py"));

  // --plot-only draws them again from curves.csv and results.csv.
  fs::remove(out / "curves.png");
  fs::remove(out / "curves.svg");
  const CliResult again =
      run_cli("reproduce --require-plots --plot-only " + quoted(out), scratch.path());
  ASSERT_EQ(again.exit_code, 0) << again.out << again.err;
  expect_png(out / "curves.png");
  expect_svg(out / "curves.svg", scratch.path());
}

// A refusal: non-zero exit, one line on stderr naming the problem.
void expect_refusal(const CliResult& r, const std::string& says) {
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_NE(r.err.find(says), std::string::npos) << r.err;
}

TEST(Reproduce, RefusesUnknownAlgorithmsAndEnvironmentsListingTheValidOnes) {
  ScratchDir scratch("reproduce-names");
  const fs::path out = scratch.path() / "out";
  CliResult r =
      run_cli("reproduce --quick --out " + quoted(out) + " --algos paper,dqn", scratch.path());
  expect_refusal(r, "unknown 'dqn'; valid: paper, stable, authors, cql, optidice");
  r = run_cli("reproduce --quick --out " + quoted(out) + " --envs CartPole-v1,Pong-v5",
              scratch.path());
  expect_refusal(r, "unknown 'Pong-v5'; valid: CartPole-v1, Acrobot-v1, LunarLander-v3");
  r = run_cli("reproduce --quick --out " + quoted(out) + " --algos cql,cql", scratch.path());
  expect_refusal(r, "lists 'cql' twice");
  r = run_cli("reproduce --quick --out " + quoted(out) + " --behavior heuristic:1.5",
              scratch.path());
  expect_refusal(r, "--behavior heuristic:1.5");
  r = run_cli("reproduce --quick --out " + quoted(out) + " --behavior greedy", scratch.path());
  expect_refusal(r, "--behavior must be ppo or heuristic:EPS");
  r = run_cli("reproduce --quick --out " + quoted(out) + " --seeds 0", scratch.path());
  expect_refusal(r, "--seeds must be at least 1");
  EXPECT_FALSE(fs::exists(out)) << "nothing is written before the arguments are checked";
}

TEST(Reproduce, RefusesAnExistingFolderWithoutForceAndForceOnAForeignOne) {
  ScratchDir scratch("reproduce-existing");
  const fs::path out = scratch.path() / "out";
  fs::create_directories(out);
  std::ofstream(out / "notes.txt") << "keep me\n";
  CliResult r = run_cli("reproduce --quick --out " + quoted(out), scratch.path());
  expect_refusal(r, "exists and is not empty; choose another folder or pass --force");
  // --force replaces only a folder that reproduce wrote.
  r = run_cli("reproduce --quick --force --out " + quoted(out), scratch.path());
  expect_refusal(r, "has none; remove it yourself");
  EXPECT_EQ(read_text(out / "notes.txt"), "keep me\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(out), fs::directory_iterator{}), 1);
}

// Sets an environment variable for the children of a test, and unsets it afterwards.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() { ::unsetenv(name_); }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
};

// One small run: a heuristic behaviour (no PPO), one algorithm, --data-seed reaching collect,
// --force replacing what an earlier reproduce left, and no Python with matplotlib: every output
// but the plots, a warning saying how to get them, and exit 0 unless --require-plots.
TEST(Reproduce, ForceReplacesAnEarlierRunAndDataSeedReachesCollect) {
  ScratchDir scratch("reproduce-force");
  const fs::path out = scratch.path() / "out";
  fs::create_directories(out / "CartPole-v1");
  std::ofstream(out / "reproduce.json") << "{}\n";
  std::ofstream(out / "CartPole-v1" / "stale.txt") << "from an earlier run\n";
  const std::string no_python = (scratch.path() / "no-such-python3").string();
  CliResult r;
  {
    const ScopedEnv python("GLADIUS_PYTHON", no_python);
    r = run_cli(
        "reproduce --quick --force --envs CartPole-v1 --algos cql "
        "--behavior heuristic:0.3 --data-seed 7 --seeds 1 --ensemble 2 --out " +
            quoted(out),
        scratch.path());
  }
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.err.find("no Python with matplotlib (" + no_python + ": not found)"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("apt-get install python3-matplotlib"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "curves.png"));
  for (const char* name : {"results.csv", "results.md", "curves.csv", "plot_curves.py"}) {
    EXPECT_TRUE(fs::exists(out / name)) << name;
  }
  EXPECT_FALSE(fs::exists(out / "CartPole-v1" / "stale.txt"));
  EXPECT_FALSE(fs::exists(out / "CartPole-v1" / "ppo.log")) << "a heuristic behaviour needs no PPO";
  const nlohmann::json collection =
      nlohmann::json::parse(read_text(out / "CartPole-v1" / "data" / "collection.json"));
  EXPECT_EQ(collection["seed"], 7);
  EXPECT_EQ(collection["transitions"], 20000);
  EXPECT_EQ(collection["parts"][0]["policy"], "heuristic:0.3");
  const Table results = read_table(out / "results.csv");
  ASSERT_EQ(results.rows.size(), 1u);
  EXPECT_EQ(results.rows[0].at("algo"), "cql");
  EXPECT_EQ(results.rows[0].at("seeds"), "1");
  // --ensemble 2: the one seed is two replicas acting as one policy, counted once.
  EXPECT_EQ(nlohmann::json::parse(read_text(out / "reproduce.json")).at("ensemble"), 2);
  const nlohmann::json trained =
      nlohmann::json::parse(read_text(out / "CartPole-v1" / "cql" / "run.json")).at("config");
  EXPECT_EQ(trained.at("ensemble"), 2);
  EXPECT_EQ(trained.at("replicas").size(), 2u);
  EXPECT_NE(read_text(out / "results.md").find("each an ensemble of 2 replicas"),
            std::string::npos);

  {
    const ScopedEnv python("GLADIUS_PYTHON", no_python);
    expect_refusal(run_cli("reproduce --require-plots --plot-only " + quoted(out), scratch.path()),
                   "apt-get install python3-matplotlib");
  }
  const CliResult plotted =
      run_cli("reproduce --require-plots --plot-only " + quoted(out), scratch.path());
  ASSERT_EQ(plotted.exit_code, 0) << plotted.err;
  expect_png(out / "curves.png");
}

TEST(Reproduce, PlotOnlyNeedsAFinishedFolder) {
  ScratchDir scratch("reproduce-plot-only");
  const CliResult r = run_cli("reproduce --plot-only " + quoted(scratch.path()), scratch.path());
  expect_refusal(r, "no curves.csv");
}

// A child that fails stops the command, which names the run and its log. Here the shell's
// file-size limit (ulimit -f, in blocks of 512 bytes or more) kills collect as it writes the
// dataset, which is hundreds of kilobytes, while reproduce's own small files fit.
TEST(Reproduce, AFailingRunStopsTheCommandNamingItsLog) {
  ScratchDir scratch("reproduce-failing");
  const fs::path out = scratch.path() / "out";
  const std::string command = "ulimit -f 64 && '" + std::string(GLADIUS_CLI_PATH) +
                              "' reproduce --quick --envs CartPole-v1 --algos cql "
                              "--behavior heuristic:0.3 --out " +
                              quoted(out) + " >'" + (scratch.path() / "o").string() + "' 2>'" +
                              (scratch.path() / "e").string() + "'";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_NE(WEXITSTATUS(status), 0);
  const std::string err = read_text(scratch.path() / "e");
  EXPECT_NE(err.find("run CartPole-v1/collect failed (killed by signal"), std::string::npos) << err;
  EXPECT_NE(err.find((out / "CartPole-v1" / "collect.log").string()), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out / "results.csv"));
  EXPECT_FALSE(fs::exists(out / "CartPole-v1" / "cql.log")) << "the training never started";
}

}  // namespace
}  // namespace gladius::test
