#include "host/cli/reproduce_plan.hpp"

#include <algorithm>
#include <set>
#include <sstream>
#include <stdexcept>
#include <variant>

#include "gladius/off_gladius_presets.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

std::string join(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& n : names) text += (text.empty() ? "" : ", ") + n;
  return text;
}

// The iterations a training task runs, for its progress line: the algorithm's for the
// environment, after its preset (which may set the run's length).
std::int64_t planned_iterations(const ReproduceAlgo& algo, const std::string& env) {
  AlgoConfig config = default_algo_config(algo.train_algo, env);
  if (auto* c = std::get_if<OffGladiusConfig>(&config); c != nullptr && !algo.preset.empty()) {
    apply_off_gladius_preset(parse_off_gladius_preset(algo.preset), *c, env);
  }
  return common_config(config).iterations;
}

}  // namespace

const std::vector<ReproduceEnv>& reproduce_envs() {
  static const std::vector<ReproduceEnv> envs = {
      {"CartPole-v1", 475.0}, {"Acrobot-v1", -100.0}, {"LunarLander-v3", 200.0}};
  return envs;
}

double solved_threshold(const std::string& env_id) {
  for (const ReproduceEnv& e : reproduce_envs()) {
    if (e.id == env_id) return e.solved_threshold;
  }
  throw std::invalid_argument("no solved threshold for " + env_id);
}

const std::vector<ReproduceAlgo>& reproduce_algos() {
  static const std::vector<ReproduceAlgo> algos = {{"paper", Algo::kOffGladius, "paper"},
                                                   {"stable", Algo::kOffGladius, "stable"},
                                                   {"authors", Algo::kOffGladius, "authors"},
                                                   {"cql", Algo::kCql, ""},
                                                   {"optidice", Algo::kOptiDice, ""}};
  return algos;
}

std::vector<std::string> parse_name_list(const std::string& text,
                                         const std::vector<std::string>& valid,
                                         const std::string& flag) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  std::istringstream in(text);
  for (std::string name; std::getline(in, name, ',');) {
    if (name.empty()) {
      throw std::invalid_argument(flag + " has an empty entry in '" + text +
                                  "'; valid: " + join(valid));
    }
    if (std::find(valid.begin(), valid.end(), name) == valid.end()) {
      throw std::invalid_argument(flag + ": unknown '" + name + "'; valid: " + join(valid));
    }
    if (!seen.insert(name).second) {
      throw std::invalid_argument(flag + " lists '" + name + "' twice");
    }
    names.push_back(name);
  }
  if (names.empty()) throw std::invalid_argument(flag + " is empty; valid: " + join(valid));
  return names;
}

ReproduceScale reproduce_scale(bool quick) {
  if (quick) {
    // CI-sized: 20k transitions in the paper's 7:3 mix, a PPO policy of at most 20k steps
    // (seconds each), 400 iterations evaluated every 100 over 3 episodes. Batch 256, the
    // smallest of the paper's grid {256, 512, 1024}: a quarter of the CPU time per iteration.
    return ReproduceScale{14000, 6000, 20000, 400, 100, 3, 256};
  }
  // Section 7's 700k + 300k transitions; Appendix B.1's evaluation every 1000 iterations over
  // 10 episodes, and each algorithm's per-environment iterations and batch.
  return ReproduceScale{700000, 300000, 0, 0, 1000, 10, 0};
}

ReproducePlan plan_reproduction(const ReproduceSettings& s, const fs::path& out) {
  const ReproduceScale scale = reproduce_scale(s.quick);
  const std::string seed = std::to_string(s.data_seed);
  ReproducePlan plan;
  std::vector<std::size_t> collect_tasks;  // per environment
  for (const std::string& env : s.envs) {
    const fs::path dir = out / env;
    const fs::path data = dir / "data";
    std::vector<std::size_t> collect_after;
    std::string behavior = s.behavior;
    if (s.behavior == "ppo") {
      const fs::path policy = dir / "ppo.gppo";
      Task ppo{env + "/ppo",
               {"ppo", "--env", env, "--out", policy.string(), "--seed", seed},
               dir / "ppo.log",
               {},
               {},
               0};
      if (scale.ppo_max_steps > 0) {
        ppo.args.insert(ppo.args.end(), {"--max-steps", std::to_string(scale.ppo_max_steps)});
      }
      collect_after.push_back(plan.tasks.size());
      plan.tasks.push_back(std::move(ppo));
      behavior = "ppo:" + policy.string();
    }
    Task collect{
        env + "/collect",
        {"collect", "--env", env, "--behavior", behavior, "--out", data.string(), "--seed", seed},
        dir / "collect.log",
        collect_after,
        {},
        0};
    collect.args.insert(collect.args.end(),
                        {"--transitions", std::to_string(scale.behavior_transitions),
                         "--random-transitions", std::to_string(scale.random_transitions)});
    collect_tasks.push_back(plan.tasks.size());
    plan.tasks.push_back(std::move(collect));
    plan.datasets.push_back(data);
  }
  // The training runs after every data task, so that all datasets are being built before any
  // training takes a job slot.
  for (std::size_t e = 0; e < s.envs.size(); ++e) {
    const std::string& env = s.envs[e];
    for (const std::string& name : s.algos) {
      const auto algo = std::find_if(reproduce_algos().begin(), reproduce_algos().end(),
                                     [&](const ReproduceAlgo& a) { return a.name == name; });
      if (algo == reproduce_algos().end()) throw std::invalid_argument("unknown algorithm " + name);
      const fs::path run_dir = out / env / name;
      Task train{env + "/" + name,
                 {"train", "--algo", std::string(algo_name(algo->train_algo)), "--dataset",
                  plan.datasets[e].string(), "--env", env, "--backend", s.backend, "--seeds",
                  std::to_string(s.seeds), "--eval-every", std::to_string(scale.eval_every),
                  "--eval-episodes", std::to_string(scale.eval_episodes), "--log-every",
                  std::to_string(scale.eval_every), "--out", run_dir.string()},
                 out / env / (name + ".log"),
                 {collect_tasks[e]},
                 run_dir / "metrics.csv",
                 scale.iterations > 0 ? scale.iterations : planned_iterations(*algo, env)};
      if (!algo->preset.empty()) {
        train.args.insert(train.args.end(), {"--preset", algo->preset});
      }
      if (scale.iterations > 0) {
        train.args.insert(train.args.end(), {"--iters", std::to_string(scale.iterations)});
      }
      if (scale.batch > 0) {
        train.args.insert(train.args.end(), {"--batch", std::to_string(scale.batch)});
      }
      if (s.ensemble > 1) {
        train.args.insert(train.args.end(), {"--ensemble", std::to_string(s.ensemble)});
      }
      plan.runs.push_back({plan.tasks.size(), env, name, run_dir});
      plan.tasks.push_back(std::move(train));
    }
  }
  return plan;
}

}  // namespace gladius::cli
