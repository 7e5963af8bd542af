// `gladius train` with the stabiliser flags and presets: list flags join the replica grid, every
// replica's options and loss diagnostics reach metrics.csv, run.json records them, and misuse is
// refused with one line naming the flag.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "gladius/checkpoint.hpp"
#include "tests/cpu/cli/cli_runner.hpp"

namespace gladius {
namespace {

using test::CliResult;
using test::quoted;
using test::run_cli;
using test::ScratchDir;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

// metrics.csv as one map of column -> value per row.
std::vector<std::map<std::string, std::string>> read_rows(const fs::path& file) {
  std::istringstream in(test::read_text(file));
  auto split = [](const std::string& line) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    return cells;
  };
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = split(line);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    EXPECT_EQ(cells.size(), header.size()) << line;
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(row);
  }
  return rows;
}

class StabiliserFlags : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = std::make_unique<ScratchDir>(
        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    data_ = dir() / "data";
    ASSERT_EQ(run("tabular --out " + quoted(data_) + " --episodes 200").exit_code, 0);
  }
  CliResult run(const std::string& args) { return run_cli(args, dir()); }
  const fs::path& dir() const { return scratch_->path(); }
  std::string train(const fs::path& out) {
    return "train --dataset " + quoted(data_) + " --out " + quoted(out) +
           " --iters 20 --log-every 10 --batch 32 --hidden 8 --xi-steps 2 ";
  }

  std::unique_ptr<ScratchDir> scratch_;
  fs::path data_;
};

TEST_F(StabiliserFlags, ListsJoinTheReplicaGridAndReachTheMetrics) {
  const fs::path out = dir() / "grid";
  const CliResult r = run(train(out) +
                          "--debias-weight 0,1 --grad-clip 0,0.5 --abs-residual 1 --huber 0.7 "
                          "--weight-decay 1e-3 --lr-decay 1e-4 --init-bias auto --seeds 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = read_rows(out / "metrics.csv");
  ASSERT_EQ(rows.size(), 2u * 8u);  // 2 log rows x (2 x 2 x 2 seeds) replicas
  std::map<std::string, int> combos;
  for (const auto& row : rows) {
    combos[row.at("debias_weight") + "/" + row.at("grad_clip")] += 1;
    EXPECT_EQ(row.at("abs_residual"), "1");
    EXPECT_EQ(row.at("huber"), "0.7");
    EXPECT_EQ(row.at("weight_decay"), "0.001");
    EXPECT_EQ(row.at("lr_decay"), "0.0001");
    EXPECT_EQ(row.at("init_bias"), "auto");
    for (const char* column : {"td_term", "debias_term", "negative_rows", "max_abs_q",
                               "q_grad_norm", "xi_grad_norm", "greedy_a0"}) {
      ASSERT_FALSE(row.at(column).empty()) << column;
      EXPECT_GE(std::stod(row.at(column)), 0.0) << column;
    }
    EXPECT_GT(std::stod(row.at("q_grad_norm")), 0.0);
    EXPECT_GT(std::stod(row.at("max_abs_q")), 0.0);
    // The greedy shares of the probe states sum to 1.
    double shares = 0;
    for (const auto& [key, value] : row)
      if (key.rfind("greedy_a", 0) == 0) shares += std::stod(value);
    EXPECT_NEAR(shares, 1.0, 1e-5);  // each share printed to 6 digits
  }
  EXPECT_EQ(combos.size(), 4u);
  for (const auto& [combo, count] : combos) EXPECT_EQ(count, 4) << combo;

  const auto record = nlohmann::json::parse(test::read_text(out / "run.json"));
  EXPECT_EQ(record.at("preset"), "paper");
  const auto& replicas = record.at("config").at("replicas");
  ASSERT_EQ(replicas.size(), 8u);
  EXPECT_EQ(replicas[0].at("debias_weight"), 0.0);
  EXPECT_EQ(replicas[0].at("abs_residual"), true);
  EXPECT_EQ(replicas[0].at("init_bias_from_data"), true);
}

// --debias-cap joins the grid and is recorded where a resume or a reader looks for it: the
// metrics, run.json and the checkpoint's config.
TEST_F(StabiliserFlags, DebiasCapJoinsTheGridAndReachesRunJsonAndTheCheckpoint) {
  const fs::path out = dir() / "cap";
  const CliResult r = run(train(out) + "--debias-cap 0,0.5 --seeds 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = read_rows(out / "metrics.csv");
  ASSERT_EQ(rows.size(), 2u * 4u);
  std::map<std::string, int> caps;
  for (const auto& row : rows) caps[row.at("debias_cap")] += 1;
  EXPECT_EQ(caps, (std::map<std::string, int>{{"0", 4}, {"0.5", 4}}));
  const auto replicas =
      nlohmann::json::parse(test::read_text(out / "run.json")).at("config").at("replicas");
  ASSERT_EQ(replicas.size(), 4u);
  EXPECT_EQ(replicas[0].at("debias_cap"), 0.0);
  EXPECT_EQ(replicas[3].at("debias_cap"), 0.5);
  const Checkpoint c = load_checkpoint(out / "checkpoint-20.gckpt");
  ASSERT_EQ(c.common().replicas.size(), 4u);
  EXPECT_EQ(c.common().replicas[1].debias_cap, 0.0f);
  EXPECT_EQ(c.common().replicas[2].debias_cap, 0.5f);
  // The capped replicas train differently from their uncapped twins of the same seed.
  const NetworkState& q = c.state.networks.at(0);
  EXPECT_NE(q.replica_params(0), q.replica_params(2));
}

// --average-q joins the grid like the other switches; the averaging replica's acting network,
// the checkpoint's first and what `gladius q` prints, is no longer its last Q.
TEST_F(StabiliserFlags, AverageQJoinsTheGridAndActsWithTheMean) {
  const fs::path out = dir() / "average";
  const CliResult r = run(train(out) + "--average-q 0,1 --average-window 5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = read_rows(out / "metrics.csv");
  ASSERT_EQ(rows.size(), 2u * 2u);
  EXPECT_EQ(rows[0].at("average_q"), "0");
  EXPECT_EQ(rows[1].at("average_q"), "1");
  // Averaging changes what acts, not what trains: both replicas have the same seed.
  EXPECT_EQ(rows[0].at("descent_loss"), rows[1].at("descent_loss"));
  const auto config = nlohmann::json::parse(test::read_text(out / "run.json")).at("config");
  EXPECT_EQ(config.at("average_window"), 5);
  EXPECT_EQ(config.at("replicas").at(1).at("average_q"), true);

  const std::string q = "q --checkpoint " + quoted(out / "checkpoint-20.gckpt") + " --obs " +
                        quoted(data_ / "states.csv") + " --replica ";
  const CliResult last = run(q + "0"), mean = run(q + "1");
  ASSERT_EQ(last.exit_code, 0) << last.err;
  ASSERT_EQ(mean.exit_code, 0) << mean.err;
  EXPECT_NE(last.out, mean.out);
}

// --support-filter joins the grid; the filter changes acting only, its behaviour network's
// cross-entropy reaches the metrics, and `gladius eval` acts through the stored network (or says
// why it cannot).
TEST_F(StabiliserFlags, SupportFilterJoinsTheGridAndEvalActsThroughIt) {
  const fs::path out = dir() / "filter";
  const CliResult r = run(train(out) + "--support-filter 0,0.5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = read_rows(out / "metrics.csv");
  ASSERT_EQ(rows.size(), 2u * 2u);
  EXPECT_EQ(rows[0].at("support_filter"), "0");
  EXPECT_EQ(rows[1].at("support_filter"), "0.5");
  EXPECT_EQ(rows[0].at("descent_loss"), rows[1].at("descent_loss"));  // same seed, same training
  for (const auto& row : rows) {
    ASSERT_FALSE(row.at("behavior_loss").empty());
    EXPECT_GT(std::stod(row.at("behavior_loss")), 0.0);
  }
  const auto config = nlohmann::json::parse(test::read_text(out / "run.json")).at("config");
  EXPECT_EQ(config.at("replicas").at(1).at("support_filter"), 0.5);

  const fs::path cartpole = dir() / "cartpole";
  ASSERT_EQ(run("collect --env CartPole-v1 --behavior heuristic:0.3 --transitions 3000 "
                "--random-transitions 1000 --out " +
                quoted(cartpole))
                .exit_code,
            0);
  const std::string trained = "train --dataset " + quoted(cartpole) +
                              " --iters 30 --log-every 10 --batch 64 --hidden 16 --xi-steps 1 ";
  const fs::path filtered = dir() / "cp-filter", plain = dir() / "cp-plain";
  ASSERT_EQ(run(trained + "--support-filter 0.5 --out " + quoted(filtered)).exit_code, 0);
  ASSERT_EQ(run(trained + "--out " + quoted(plain)).exit_code, 0);
  const std::string eval = "eval --env CartPole-v1 --policy greedy --episodes 2 --checkpoint ";
  const CliResult within = run(eval + quoted(filtered));
  ASSERT_EQ(within.exit_code, 0) << within.err;
  EXPECT_THAT(within.out, HasSubstr("within the data's actions (tau 0.5"));
  const CliResult off = run(eval + quoted(filtered) + " --support-filter 0");
  ASSERT_EQ(off.exit_code, 0) << off.err;
  EXPECT_THAT(off.out, ::testing::Not(HasSubstr("within the data's actions")));
  const CliResult none = run(eval + quoted(plain) + " --support-filter 0.5");
  EXPECT_NE(none.exit_code, 0);
  EXPECT_THAT(none.err, HasSubstr("holds no behaviour network"));
  EXPECT_NE(run(train(dir() / "bad") + "--support-filter 1.5").exit_code, 0);
  EXPECT_NE(run(train(dir() / "cql") + "--algo cql --support-filter 0.5").exit_code, 0);
}

// --layer-norm reaches run.json and the checkpoint, whose Q acts with it; the export, which has
// no layer norm, says so instead of writing a network that would compute something else.
TEST_F(StabiliserFlags, LayerNormIsRecordedAndTheCheckpointActsWithIt) {
  const fs::path normed = dir() / "normed", plain = dir() / "plain";
  const CliResult r = run(train(normed) + "--layer-norm 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("layer-norm"));
  ASSERT_EQ(run(train(plain) + "--layer-norm 0").exit_code, 0);
  EXPECT_EQ(
      nlohmann::json::parse(test::read_text(normed / "run.json")).at("config").at("layer_norm"),
      true);
  EXPECT_EQ(
      nlohmann::json::parse(test::read_text(plain / "run.json")).at("config").at("layer_norm"),
      false);
  const std::string q = " --obs " + quoted(data_ / "states.csv") + " --replica 0";
  const CliResult with = run("q --checkpoint " + quoted(normed / "checkpoint-20.gckpt") + q);
  const CliResult without = run("q --checkpoint " + quoted(plain / "checkpoint-20.gckpt") + q);
  ASSERT_EQ(with.exit_code, 0) << with.err;
  ASSERT_EQ(without.exit_code, 0) << without.err;
  EXPECT_NE(with.out, without.out);
  const fs::path onnx = dir() / "q.onnx";
  const CliResult exported =
      run("export --checkpoint " + quoted(normed) + " --format onnx --out " + quoted(onnx));
  EXPECT_NE(exported.exit_code, 0);
  EXPECT_THAT(exported.err, HasSubstr("layer norm"));
  EXPECT_FALSE(fs::exists(onnx));
}

TEST_F(StabiliserFlags, PresetsApplyAndFlagsOverrideThem) {
  const fs::path out = dir() / "stable";
  const CliResult r = run(train(out) + "--preset stable --grad-clip 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("stable preset"));
  const auto record = nlohmann::json::parse(test::read_text(out / "run.json"));
  EXPECT_EQ(record.at("preset"), "stable");
  const auto& replica = record.at("config").at("replicas").at(0);
  EXPECT_EQ(replica.at("init_bias_from_data"), true);
  EXPECT_EQ(replica.at("grad_clip"), 2.0);

  const fs::path authors = dir() / "authors";
  const CliResult a = run(train(authors) + "--preset authors");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto config = nlohmann::json::parse(test::read_text(authors / "run.json")).at("config");
  EXPECT_NEAR(config.at("gamma").get<double>(), 0.95, 1e-6);
  EXPECT_EQ(config.at("replicas").at(0).at("abs_residual"), true);
}

TEST_F(StabiliserFlags, MisuseIsRefusedNamingTheFlag) {
  struct Case {
    std::string flags, needle;
  };
  const std::vector<Case> cases = {
      {"--debias-weight 1.5", "debias_weight"},
      {"--debias-weight -1", "--debias-weight"},
      {"--abs-residual 2", "--abs-residual"},
      {"--debias-cap 1.5", "debias_cap"},
      {"--debias-cap -0.5", "--debias-cap"},
      {"--algo cql --debias-cap 0.5", "--algo off-gladius"},
      {"--grad-clip x", "--grad-clip"},
      {"--lr-decay 1e-5 --schedule inverse_time", "lr_decay"},
      {"--algo cql --debias-weight 0", "--algo off-gladius"},
      {"--algo optidice --preset stable", "--algo off-gladius"},
      {"--preset fast", "--preset"},
      {"--init-bias high", "--init-bias"},
      {"--average-q 2", "--average-q"},
      {"--average-window 0", "average_window"},
      {"--algo cql --average-q 1", "--algo off-gladius"},
      {"--algo optidice --average-window 10", "--algo off-gladius"},
      {"--layer-norm 2", "--layer-norm"},
      {"--algo cql --layer-norm 1", "--algo off-gladius"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const fs::path out = dir() / ("bad" + std::to_string(i++));
    const CliResult r = run(train(out) + c.flags);
    EXPECT_NE(r.exit_code, 0) << c.flags;
    EXPECT_EQ(r.err_lines(), 1) << c.flags << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(c.needle)) << c.flags;
    EXPECT_FALSE(fs::exists(out / "metrics.csv")) << c.flags;
  }
}

}  // namespace
}  // namespace gladius
