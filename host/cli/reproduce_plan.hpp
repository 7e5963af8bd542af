// What `gladius reproduce` runs: per environment a PPO behaviour policy (unless a heuristic
// behaviour is asked for), the paper's mixed dataset, then one training run per algorithm with
// the seeds as replicas, as subcommands of the same driver.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "gladius/trainer.hpp"

#include "host/cli/task_runner.hpp"

namespace gladius::cli {

// An environment of the paper's Figure 1 and the return its panel draws as "solved".
struct ReproduceEnv {
  std::string id;
  double solved_threshold;
};
// CartPole-v1 475, Acrobot-v1 -100, LunarLander-v3 200, in that order.
const std::vector<ReproduceEnv>& reproduce_envs();
// Throws std::invalid_argument for an environment not in reproduce_envs().
double solved_threshold(const std::string& env_id);

// An entry of --algos: the Off-GLADIUS presets paper, stable and authors, and the baselines.
struct ReproduceAlgo {
  std::string name;                     // as in --algos, and the run's folder and curve label
  Algo train_algo = Algo::kOffGladius;  // gladius train --algo
  std::string preset;                   // gladius train --preset ("" for a baseline)
};
// paper, stable, authors, cql, optidice, in that order.
const std::vector<ReproduceAlgo>& reproduce_algos();

// "a,b" -> {"a", "b"}, each one of `valid`; throws std::invalid_argument naming `flag`, the
// offending entry and the valid ones for an unknown, empty or repeated entry.
std::vector<std::string> parse_name_list(const std::string& text,
                                         const std::vector<std::string>& valid,
                                         const std::string& flag);

struct ReproduceSettings {
  std::vector<std::string> envs, algos;
  int seeds = 5;
  int ensemble = 1;  // replicas per seed that act as one policy (gladius train --ensemble)
  std::string backend = "cuda";
  std::string behavior = "ppo";  // or "heuristic:EPS"
  std::uint64_t data_seed = 0;
  bool quick = false;
};

// The sizes of a run: the paper's (Section 7, Appendix B.1) or --quick's CI-sized ones.
struct ReproduceScale {
  std::int64_t behavior_transitions, random_transitions;
  std::int64_t ppo_max_steps;  // 0: ppo's own default
  std::int64_t iterations;     // 0: each algorithm's per-environment default
  std::int64_t eval_every;
  int eval_episodes;
  int batch;  // 0: each algorithm's default
};
ReproduceScale reproduce_scale(bool quick);

// One training run of the plan: `task` indexes ReproducePlan::tasks.
struct ReproduceRun {
  std::size_t task;
  std::string env, algo;
  std::filesystem::path dir;  // the train --out folder, with metrics.csv
};

struct ReproducePlan {
  std::vector<Task> tasks;  // data tasks first, then the training runs
  std::vector<ReproduceRun> runs;
  std::vector<std::filesystem::path> datasets;  // per settings.envs entry: the dataset folder
};

// The tasks for `settings` writing under `out`: DIR/E/ppo.gppo, DIR/E/data, DIR/E/<algo>/,
// each with its log DIR/E/<name>.log.
ReproducePlan plan_reproduction(const ReproduceSettings& settings,
                                const std::filesystem::path& out);

}  // namespace gladius::cli
