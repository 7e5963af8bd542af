// `gladius tabular`, `gladius train` and `gladius q` end to end, and every refusal of bad input:
// one line on stderr naming the problem, a non-zero exit, no partial output.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cpu/cli/cli_runner.hpp"

namespace gladius {
namespace {

using test::CliResult;
using test::quoted;
using test::run_cli;
using test::ScratchDir;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = std::make_unique<ScratchDir>(
        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    data_ = dir() / "data";
    const CliResult r = run("tabular --out '" + data_.string() + "' --episodes 300");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  CliResult run(const std::string& args) { return run_cli(args, dir()); }
  const fs::path& dir() const { return scratch_->path(); }

  // A refusal: non-zero exit, exactly one line on stderr, containing every `needle`.
  void expect_refusal(const std::string& args, const std::vector<std::string>& needles) {
    const CliResult r = run(args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(r.err_lines(), 1) << args << "\nstderr: " << r.err;
    for (const auto& n : needles) EXPECT_THAT(r.err, HasSubstr(n)) << args;
  }

  std::unique_ptr<ScratchDir> scratch_;
  fs::path data_;
};

TEST_F(CliTest, TrainThenQOnAMinariDataset) {
  const fs::path run_dir = dir() / "run";
  // Each accepted path form of the dataset.
  for (const fs::path& dataset : {data_, data_ / "data", data_ / "data" / "main_data.hdf5"}) {
    const CliResult r =
        run("train --dataset " + quoted(dataset) + " --out " + quoted(run_dir) + " --config " +
            quoted(data_ / "train.toml") + " --iters 300 --log-every 100 --force");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("iteration 300"));
  }
  ASSERT_TRUE(fs::exists(run_dir / "checkpoint-300.gckpt"));
  ASSERT_TRUE(fs::exists(run_dir / "run.json"));
  std::istringstream metrics(test::read_text(run_dir / "metrics.csv"));
  std::string header, line;
  std::getline(metrics, header);
  EXPECT_THAT(header, HasSubstr("iteration,replica,seed,lr_q,lr_xi,lambda,descent_loss"));
  int rows = 0;
  while (std::getline(metrics, line)) ++rows;
  EXPECT_EQ(rows, 3);
  for (const auto& entry : fs::directory_iterator(run_dir)) {
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << entry.path();
  }

  const CliResult q =
      run("q --checkpoint " + quoted(run_dir) + " --obs " + quoted(data_ / "states.csv") +
          " --reference " + quoted(data_ / "q_star.csv"));
  ASSERT_EQ(q.exit_code, 0) << q.err;
  std::istringstream table(q.out);
  std::getline(table, header);
  EXPECT_EQ(header, "q0,q1,q2,v,pi0,pi1,pi2,ref_q0,ref_q1,ref_q2");
  rows = 0;
  while (std::getline(table, line)) {
    ++rows;
    std::vector<double> values;
    std::stringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) values.push_back(std::stod(cell));
    ASSERT_EQ(values.size(), 10u);
    const double pi_sum = values[4] + values[5] + values[6];
    EXPECT_NEAR(pi_sum, 1.0, 1e-5);
    EXPECT_GE(values[3], std::max({values[0], values[1], values[2]}) - 1e-5);  // V >= max Q
  }
  EXPECT_EQ(rows, 6);
  EXPECT_THAT(q.err, HasSubstr("max |q - ref_q|"));
}

TEST_F(CliTest, ReplicaGridTrainsEveryCombination) {
  const fs::path run_dir = dir() / "grid";
  const CliResult r = run("train --dataset " + quoted(data_) + " --out " + quoted(run_dir) +
                          " --hidden 8 --batch 64 --iters 20 --log-every 20 --seeds 2"
                          " --lr-q 1e-3,3e-4 --lambda 0.5 --metrics-format jsonl");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream metrics(test::read_text(run_dir / "metrics.jsonl"));
  std::string line;
  int rows = 0;
  while (std::getline(metrics, line)) {
    EXPECT_THAT(line, HasSubstr("\"descent_loss\""));
    ++rows;
  }
  EXPECT_EQ(rows, 4);  // 2 seeds x 2 learning rates
  const CliResult q = run("q --checkpoint " + quoted(run_dir) + " --replica 3 --obs " +
                          quoted(data_ / "states.csv"));
  EXPECT_EQ(q.exit_code, 0) << q.err;
}

TEST_F(CliTest, RefusesBadTrainArguments) {
  const std::string base = "train --dataset " + quoted(data_) + " --out " + quoted(dir() / "r");
  expect_refusal("train --out " + quoted(dir() / "r"), {"--dataset"});
  expect_refusal("train --dataset " + quoted(dir() / "missing") + " --out " + quoted(dir() / "r"),
                 {"missing"});
  expect_refusal(base + " --hidden 128,abc", {"--hidden", "128,abc"});
  expect_refusal(base + " --lr-q -1", {"--lr-q"});
  expect_refusal(base + " --lambda 0", {"--lambda"});
  expect_refusal(base + " --gamma 1.5 --iters 1", {"gamma"});
  expect_refusal(base + " --batch 0 --iters 1", {"batch"});
  expect_refusal(base + " --backend tpu", {"--backend"});
  expect_refusal(base + " --iters ten", {"--iters"});
  expect_refusal(base + " --config " + quoted(dir() / "none.toml"), {"none.toml"});
  EXPECT_FALSE(fs::exists(dir() / "r" / "checkpoint-0.gckpt"));

  std::ofstream(dir() / "bad.toml") << "gamma = 0.9\nlearning_rate = 3\n";
  expect_refusal(base + " --config " + quoted(dir() / "bad.toml"), {"bad.toml", "learning_rate"});

  // A finished run is not overwritten without --force.
  ASSERT_EQ(run(base + " --iters 2 --log-every 1 --hidden 4 --batch 8").exit_code, 0);
  expect_refusal(base + " --iters 2", {"already holds a run", "--force"});
}

TEST_F(CliTest, RefusesBadQArguments) {
  const fs::path run_dir = dir() / "run";
  ASSERT_EQ(run("train --dataset " + quoted(data_) + " --out " + quoted(run_dir) +
                " --iters 2 --log-every 1 --hidden 4 --batch 8")
                .exit_code,
            0);
  const std::string states = quoted(data_ / "states.csv");
  expect_refusal("q --checkpoint " + quoted(dir() / "nothing") + " --obs " + states, {"nothing"});
  expect_refusal("q --checkpoint " + quoted(data_) + " --obs " + states, {"no checkpoint"});
  expect_refusal("q --checkpoint " + quoted(run_dir) + " --obs " + states + " --replica 1",
                 {"--replica", "0..0"});

  std::ofstream(dir() / "short.csv") << "1,0,0\n";
  expect_refusal("q --checkpoint " + quoted(run_dir) + " --obs " + quoted(dir() / "short.csv"),
                 {"short.csv:1", "expects 6"});
  std::ofstream(dir() / "nan.csv") << "s0,s1,s2,s3,s4,s5\n1,0,0,0,0,0\n0,1,nan,0,0,0\n";
  expect_refusal("q --checkpoint " + quoted(run_dir) + " --obs " + quoted(dir() / "nan.csv"),
                 {"nan.csv:3 column 3"});

  // Damaged checkpoints: truncated, one flipped byte, not a checkpoint at all.
  const fs::path good = run_dir / "checkpoint-2.gckpt";
  const std::string bytes = test::read_text(good);
  std::ofstream(dir() / "cut.gckpt", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x10);
  std::ofstream(dir() / "flip.gckpt", std::ios::binary) << flipped;
  std::ofstream(dir() / "text.gckpt") << "hello";
  for (const char* name : {"cut.gckpt", "flip.gckpt"}) {
    expect_refusal("q --checkpoint " + quoted(dir() / name) + " --obs " + states,
                   {name, "checksum"});
  }
  expect_refusal("q --checkpoint " + quoted(dir() / "text.gckpt") + " --obs " + states,
                 {"text.gckpt", "not a gladius checkpoint"});
}

}  // namespace
}  // namespace gladius
