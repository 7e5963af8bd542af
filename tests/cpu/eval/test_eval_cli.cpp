// The eval, collect, ppo and train --env command lines: results as documented, and every user
// error as one line on stderr with a non-zero exit.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "eval_test_support.hpp"
#include "gladius/checkpoint.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;

// Runs the command and checks it failed with one error line mentioning every `needle`.
void expect_user_error(const std::string& args, const fs::path& dir,
                       std::initializer_list<const char*> needles) {
  SCOPED_TRACE(args);
  const test::CliResult r = test::run_cli(args, dir);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(test::count_lines(r.err), 1) << r.err;
  EXPECT_EQ(r.err.rfind("gladius: error: ", 0), 0u) << r.err;
  for (const char* needle : needles) EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

// CartPole checkpoint whose greedy policy is the controller (see test_evaluation.cpp).
fs::path write_controller_checkpoint(const fs::path& dir) {
  const fs::path file = dir / "checkpoint-7.gckpt";
  save_checkpoint(file, test::linear_q_checkpoint(4, 2, {0, 0, 0, 0, 0, 0, 1.0f, 0.5f}, {0, 0}));
  return file;
}

TEST(EvalCli, JsonHasTheDocumentedKeysAndIsDeterministic) {
  const auto dir = test::scratch_dir();
  const auto a =
      test::run_cli("eval --env CartPole-v1 --policy random --episodes 7 --seed 4 --json", dir);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto j = nlohmann::json::parse(a.out);
  for (const char* key : {"mean", "std", "min", "max", "mean_length", "episodes"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["episodes"], 7);
  EXPECT_EQ(j.size(), 6u);
  const auto b =
      test::run_cli("eval --env CartPole-v1 --policy random --episodes 7 --seed 4 --json", dir);
  EXPECT_EQ(a.out, b.out);
  const auto c =
      test::run_cli("eval --env CartPole-v1 --policy random --episodes 7 --seed 5 --json", dir);
  EXPECT_NE(a.out, c.out);
}

TEST(EvalCli, GreedyFromACheckpointFileOrRunFolder) {
  const auto dir = test::scratch_dir();
  write_controller_checkpoint(dir);
  const auto greedy =
      test::run_cli("eval --env CartPole-v1 --policy greedy --episodes 3 --json --checkpoint '" +
                        dir.string() + "'",
                    dir);
  ASSERT_EQ(greedy.exit_code, 0) << greedy.err;
  EXPECT_EQ(nlohmann::json::parse(greedy.out)["mean"], 500.0);
  const auto plain = test::run_cli(
      "eval --env CartPole-v1 --policy softmax --episodes 3 "
      "--checkpoint '" +
          (dir / "checkpoint-7.gckpt").string() + "'",
      dir);
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_NE(plain.out.find("mean_length"), std::string::npos)
      << plain.out;  // An ensemble of the one replica is that replica.
  const auto ensemble = test::run_cli(
      "eval --env CartPole-v1 --policy greedy --episodes 3 --ensemble all --checkpoint '" +
          dir.string() + "'",
      dir);
  ASSERT_EQ(ensemble.exit_code, 0) << ensemble.err;
  EXPECT_NE(ensemble.out.find("of replicas 0 in"), std::string::npos) << ensemble.out;
  EXPECT_NE(ensemble.out.find("mean 500.00"), std::string::npos) << ensemble.out;
}

TEST(EvalCli, UserErrorsAreOneLine) {
  const auto dir = test::scratch_dir();
  const fs::path ckpt = write_controller_checkpoint(dir);
  const std::string c = " --checkpoint '" + ckpt.string() + "'";
  expect_user_error("eval --env CartPole-v1 --policy greedy", dir, {"--checkpoint"});
  expect_user_error("eval --env CartPole-v1 --policy softmax", dir, {"--checkpoint"});
  expect_user_error("eval --env LunarLander-v3 --policy greedy" + c, dir,
                    {"obs dim 4", "obs dim 8", "LunarLander-v3"});
  expect_user_error("eval --env MountainCar-v0 --policy random", dir,
                    {"MountainCar-v0", "CartPole-v1"});
  expect_user_error("eval --env CartPole-v1 --policy bogus", dir, {"bogus", "heuristic:EPS"});
  expect_user_error("eval --env CartPole-v1 --policy greedy --replica 2" + c, dir,
                    {"--replica 2", "replicas 0..0"});
  expect_user_error("eval --env CartPole-v1 --policy greedy --ensemble 0,1" + c, dir,
                    {"--ensemble", "'1'", "replicas 0..0"});
  expect_user_error("eval --env CartPole-v1 --policy greedy --ensemble 0,0" + c, dir,
                    {"--ensemble", "twice"});
  expect_user_error("eval --env CartPole-v1 --policy greedy --replica 0 --ensemble all" + c, dir,
                    {"--replica", "--ensemble"});
  expect_user_error("eval --env CartPole-v1 --policy random --ensemble all", dir, {"--ensemble"});
  // q checks the replica the same way, before it reads the observations.
  expect_user_error("q --replica 2 --obs '" + (dir / "none.csv").string() + "'" + c, dir,
                    {"--replica 2", "replicas 0..0"});
  expect_user_error("eval --env CartPole-v1 --policy random --episodes 0", dir, {"--episodes"});
  expect_user_error("eval --env CartPole-v1 --policy ppo:" + (dir / "none.gppo").string(), dir,
                    {"none.gppo"});
  expect_user_error("eval --env CartPole-v1 --policy ppo:" + ckpt.string(), dir, {"bad magic"});
  expect_user_error(
      "collect --env CartPole-v1 --behavior greedy --out '" + (dir / "d").string() + "'", dir,
      {"greedy"});
  expect_user_error(
      "collect --env CartPole-v1 --behavior random --transitions 0 "
      "--random-transitions 0 --out '" +
          (dir / "d").string() + "'",
      dir, {"--transitions"});
  expect_user_error("ppo --env Pong-v5 --out '" + (dir / "p.gppo").string() + "'", dir,
                    {"Pong-v5"});
  EXPECT_FALSE(fs::exists(dir / "d"));
  EXPECT_FALSE(fs::exists(dir / "p.gppo"));
}

TEST(EvalCli, PpoThenCollectWithItsPolicy) {
  const auto dir = test::scratch_dir();
  const auto policy = dir / "cartpole.gppo";
  const auto trained = test::run_cli(
      "ppo --env CartPole-v1 --target-return 40 --max-steps 20000 "
      "--quiet --out '" +
          policy.string() + "'",
      dir);
  ASSERT_EQ(trained.exit_code, 0) << trained.err;
  EXPECT_NE(trained.out.find("reached the target"), std::string::npos) << trained.out;
  const auto out = dir / "data";
  const auto collected =
      test::run_cli("collect --env CartPole-v1 --behavior ppo:'" + policy.string() +
                        "' --transitions 700 --random-transitions 300 "
                        "--random-action-prob 0.5 --out '" +
                        out.string() + "'",
                    dir);
  ASSERT_EQ(collected.exit_code, 0) << collected.err;
  const auto record = nlohmann::json::parse(test::read_text(out / "collection.json"));
  EXPECT_EQ(record["transitions"], 1000);
  EXPECT_NE(record["parts"][0]["policy"].get<std::string>().find("random actions 0.5"),
            std::string::npos);
  expect_user_error("collect --env Acrobot-v1 --behavior ppo:'" + policy.string() + "' --out '" +
                        (dir / "other").string() + "'",
                    dir, {"CartPole-v1", "Acrobot-v1"});
}

TEST(EvalCli, TrainEvaluatesOnTheEvalIterations) {
  const auto dir = test::scratch_dir();
  const auto data = dir / "data";
  ASSERT_EQ(test::run_cli("collect --env CartPole-v1 --behavior heuristic:0.5 --transitions 600 "
                          "--random-transitions 400 --out '" +
                              data.string() + "'",
                          dir)
                .exit_code,
            0);
  const auto run = dir / "run";
  const auto r = test::run_cli("train --dataset '" + data.string() + "' --out '" + run.string() +
                                   "' --iters 30 --log-every 20 --batch 32 --hidden 16 --env "
                                   "CartPole-v1 --eval-every 15 --eval-episodes 2",
                               dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("eval_return"), std::string::npos) << r.out;
  // Rows at 15 (eval), 20 (log), 30 (both).
  const std::string csv = test::read_text(run / "metrics.csv");
  std::istringstream lines(csv);
  std::string header, row15, row20, row30;
  std::getline(lines, header);
  std::getline(lines, row15);
  std::getline(lines, row20);
  std::getline(lines, row30);
  EXPECT_NE(header.find(",eval_return,eval_std"), std::string::npos) << header;
  EXPECT_EQ(row15.rfind("15,", 0), 0u) << csv;
  EXPECT_EQ(row20.rfind("20,", 0), 0u) << csv;
  EXPECT_EQ(row30.rfind("30,", 0), 0u) << csv;
  EXPECT_EQ(row20.substr(row20.size() - 2), ",,") << row20;
  EXPECT_NE(row15.substr(row15.size() - 2), ",,") << row15;

  // Without --env the dataset's env is mentioned, and no row is evaluated.
  const auto quiet =
      test::run_cli("train --dataset '" + data.string() + "' --out '" + (dir / "run2").string() +
                        "' --iters 5 --log-every 5 --batch 32 --hidden 16",
                    dir);
  ASSERT_EQ(quiet.exit_code, 0) << quiet.err;
  EXPECT_NE(quiet.out.find("--env CartPole-v1"), std::string::npos) << quiet.out;
  expect_user_error("train --dataset '" + data.string() + "' --out '" + (dir / "run3").string() +
                        "' --iters 5 --env LunarLander-v3",
                    dir, {"LunarLander-v3", "obs dim 8", "obs dim 4"});
}

// train --ensemble K: each of the --seeds S runs is K replicas with consecutive seeds, alike
// otherwise; an evaluation acts on each run's mean Q and writes the result on the run's first
// replica's row only. The final row's return is what gladius eval gives for the same members on
// the same episodes: by default the first run's K replicas, --ensemble for another run.
TEST(EvalCli, TrainWithAnEnsembleEvaluatesEachRunOnItsMembersMeanQ) {
  const auto dir = test::scratch_dir();
  const auto data = dir / "data";
  ASSERT_EQ(test::run_cli("collect --env CartPole-v1 --behavior heuristic:0.5 --transitions 600 "
                          "--random-transitions 400 --out '" +
                              data.string() + "'",
                          dir)
                .exit_code,
            0);
  const auto run = dir / "run";
  const auto r = test::run_cli("train --dataset '" + data.string() + "' --out '" + run.string() +
                                   "' --iters 40 --log-every 40 --batch 32 --hidden 16 --env "
                                   "CartPole-v1 --eval-every 40 --eval-episodes 3 --seed 4 "
                                   "--seeds 2 --ensemble 3",
                               dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("on the mean Q of replicas 0-2"), std::string::npos) << r.out;
  const nlohmann::json config =
      nlohmann::json::parse(test::read_text(run / "run.json")).at("config");
  EXPECT_EQ(config.at("ensemble"), 3);
  ASSERT_EQ(config.at("replicas").size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(config.at("replicas").at(i).at("seed"), 4 + i);

  std::istringstream lines(test::read_text(run / "metrics.csv"));
  std::string line;
  std::getline(lines, line);  // the header
  std::vector<std::string> returns;
  while (std::getline(lines, line)) {
    const std::size_t std_at = line.rfind(',');
    const std::size_t return_at = line.rfind(',', std_at - 1);
    returns.push_back(line.substr(return_at + 1, std_at - return_at - 1));
  }
  ASSERT_EQ(returns.size(), 6u);  // one row per replica at iteration 40
  for (int i : {1, 2, 4, 5}) EXPECT_EQ(returns[i], "") << "replica " << i << " is no run's first";
  auto eval = [&](const std::string& which) {
    const auto e = test::run_cli(
        "eval --env CartPole-v1 --policy greedy --episodes 3 --seed 0 --json "
        "--checkpoint '" +
            run.string() + "'" + which,
        dir);
    EXPECT_EQ(e.exit_code, 0) << e.err;
    return nlohmann::json::parse(e.out).at("mean").get<double>();
  };
  ASSERT_NE(returns[0], "");
  ASSERT_NE(returns[3], "");
  EXPECT_NEAR(std::stod(returns[0]), eval(""), 1e-3);
  EXPECT_NEAR(std::stod(returns[0]), eval(" --ensemble 0,1,2"), 1e-3);
  EXPECT_NEAR(std::stod(returns[3]), eval(" --ensemble 3,4,5"), 1e-3);
  const auto alone = test::run_cli(
      "eval --env CartPole-v1 --policy greedy --episodes 3 --replica 1 --checkpoint '" +
          run.string() + "'",
      dir);
  ASSERT_EQ(alone.exit_code, 0) << alone.err;
  EXPECT_NE(alone.out.find("of replica 1 in"), std::string::npos) << alone.out;
  const auto whole = test::run_cli(
      "eval --env CartPole-v1 --policy greedy --episodes 3 --checkpoint '" + run.string() + "'",
      dir);
  EXPECT_NE(whole.out.find("mean Q of 3 networks of replicas 0,1,2 in"), std::string::npos)
      << whole.out;

  // A grid keeps each run's members together (the seed varies fastest); misuse is one line.
  const auto grid = dir / "grid";
  const auto g = test::run_cli("train --dataset '" + data.string() + "' --out '" + grid.string() +
                                   "' --iters 4 --log-every 4 --batch 32 --hidden 8 "
                                   "--lr-q 1e-3,3e-4 --ensemble 2",
                               dir);
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const nlohmann::json grid_config =
      nlohmann::json::parse(test::read_text(grid / "run.json")).at("config");
  ASSERT_EQ(grid_config.at("replicas").size(), 4u);
  EXPECT_EQ(grid_config.at("replicas").at(0).at("lr_q"),
            grid_config.at("replicas").at(1).at("lr_q"));
  EXPECT_NE(grid_config.at("replicas").at(1).at("lr_q"),
            grid_config.at("replicas").at(2).at("lr_q"));
  const std::string train = "train --dataset '" + data.string() + "' --iters 4 --out '";
  expect_user_error(train + (dir / "bad0").string() + "' --ensemble 0", dir, {"--ensemble 0"});
  expect_user_error(train + (dir / "bad1").string() + "' --ensemble 70000", dir,
                    {"--ensemble 70000", "[1, 65536]"});
  expect_user_error(train + (dir / "bad2").string() + "' --seed 18446744073709551614 --ensemble 3",
                    dir, {"--ensemble 3", "runs past the largest seed"});
  EXPECT_FALSE(fs::exists(dir / "bad0" / "metrics.csv"));
}

}  // namespace
}  // namespace gladius
