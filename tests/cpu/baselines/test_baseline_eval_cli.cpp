// Each algorithm trained by `gladius train --algo ...` on a CartPole dataset is evaluated by
// `gladius eval --policy greedy` from its checkpoint, as an Off-GLADIUS run is.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "tests/cpu/cli/cli_runner.hpp"

namespace gladius {
namespace {

using test::CliResult;
using test::quoted;
using test::run_cli;
using test::ScratchDir;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

TEST(BaselineEvalCli, EveryAlgorithmsCheckpointEvaluatesGreedily) {
  const ScratchDir scratch("BaselineEvalCli");
  const fs::path dataset = fs::path(GLADIUS_TEST_DATA_DIR) / "minari" / "cartpole-tiny-v0";
  for (const std::string algo : {"off-gladius", "cql", "optidice"}) {
    SCOPED_TRACE(algo);
    const fs::path run_dir = scratch.path() / algo;
    const CliResult r =
        run_cli("train --algo " + algo + " --dataset " + quoted(dataset) + " --out " +
                    quoted(run_dir) + " --hidden 16 --batch 64 --iters 20 --log-every 10",
                scratch.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const CliResult e = run_cli(
        "eval --env CartPole-v1 --policy greedy --episodes 2 --checkpoint " + quoted(run_dir),
        scratch.path());
    ASSERT_EQ(e.exit_code, 0) << e.err;
    EXPECT_THAT(e.out, HasSubstr("iteration 20"));
  }
}

}  // namespace
}  // namespace gladius
