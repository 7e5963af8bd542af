// `gladius train --algo cql` then `gladius q` on the tiny tabular dataset of `gladius tabular`.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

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

TEST(CqlCli, TrainThenQOnATabularDataset) {
  const ScratchDir scratch("CqlCliTrainThenQ");
  const fs::path data = scratch.path() / "data", run_dir = scratch.path() / "run";
  const CliResult made =
      run_cli("tabular --out " + quoted(data) + " --episodes 300", scratch.path());
  ASSERT_EQ(made.exit_code, 0) << made.err;

  const CliResult r = run_cli("train --algo cql --dataset " + quoted(data) + " --out " +
                                  quoted(run_dir) + " --config " + quoted(data / "train.toml") +
                                  " --iters 300 --log-every 100 --target-update-every 100"
                                  " --cql-alpha 0.5 --metrics-format jsonl",
                              scratch.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("training CQL"));
  EXPECT_THAT(r.out, HasSubstr("iteration 300"));
  ASSERT_TRUE(fs::exists(run_dir / "checkpoint-300.gckpt"));

  const auto record = nlohmann::json::parse(test::read_text(run_dir / "run.json"));
  EXPECT_EQ(record.at("algo"), "cql");
  EXPECT_FLOAT_EQ(record.at("cql").at("alpha").get<float>(), 0.5f);
  const Checkpoint c = load_checkpoint(run_dir / "checkpoint-300.gckpt");
  EXPECT_EQ(c.algo(), Algo::kCql);
  EXPECT_EQ(c.iteration(), 300);

  std::istringstream metrics(test::read_text(run_dir / "metrics.jsonl"));
  std::string line;
  int rows = 0;
  while (std::getline(metrics, line)) {
    const auto row = nlohmann::json::parse(line);
    EXPECT_GT(row.at("ascent_loss").get<double>(), 0.0) << line;  // the conservative term
    ++rows;
  }
  EXPECT_EQ(rows, 3);

  const CliResult q =
      run_cli("q --checkpoint " + quoted(run_dir) + " --obs " + quoted(data / "states.csv"),
              scratch.path());
  ASSERT_EQ(q.exit_code, 0) << q.err;
  std::istringstream table(q.out);
  std::string header;
  std::getline(table, header);
  EXPECT_EQ(header, "q0,q1,q2,v,pi0,pi1,pi2");
  rows = 0;
  while (std::getline(table, line)) ++rows;
  EXPECT_EQ(rows, 6);
}

TEST(CqlCli, RefusesCqlFlagsWithoutCql) {
  const ScratchDir scratch("CqlCliRefuses");
  const fs::path data = scratch.path() / "data";
  ASSERT_EQ(run_cli("tabular --out " + quoted(data) + " --episodes 50", scratch.path()).exit_code,
            0);
  const CliResult r = run_cli("train --dataset " + quoted(data) + " --out " +
                                  quoted(scratch.path() / "run") + " --cql-alpha 2 --iters 10",
                              scratch.path());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--algo cql"));
}

}  // namespace
}  // namespace gladius
