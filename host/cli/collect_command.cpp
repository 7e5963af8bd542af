// gladius collect: an offline dataset the paper's way (Section 7): transitions of a behaviour
// policy then uniform-random ones (700k + 300k by default), whole episodes with the last of each
// part cut so the counts are exact, written in the Minari layout with the env id and the mean
// episode return in its metadata, and DIR/collection.json recording how it was made.
//
// Episodes are numbered across the dataset: behaviour episode k starts from reset(seed + k), and
// the random part continues the numbering, so the whole dataset is a pure function of the seed.
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>

#include "gladius/collection.hpp"
#include "gladius/dataset.hpp"
#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/number_options.hpp"
#include "host/cli/run_folder.hpp"
#include "host/core/atomic_file.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

struct CollectOptions {
  std::string env, behavior, out, dataset_id;
  std::int64_t transitions = 700000;
  std::int64_t random_transitions = 300000;
  std::uint64_t seed = 0;
  double random_action_prob = 0.3;
  int num_envs = 16;
  bool force = false;
};

// "gladius/cartpole-medium-v0" for CartPole-v1.
std::string default_dataset_id(const std::string& env_id) {
  std::string name = env_id.substr(0, env_id.rfind("-v"));
  for (char& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return "gladius/" + name + "-medium-v0";
}

std::string format_probability(double p) {
  std::ostringstream text;
  text << p;
  return text.str();
}

nlohmann::json part_json(const std::string& policy, std::uint64_t first_seed,
                         const CollectionStats& s) {
  return {{"policy", policy},
          {"first_seed", first_seed},
          {"transitions", s.transitions},
          {"episodes", s.episodes},
          {"cut_episodes", s.cut_episodes},
          {"mean_return_whole_episodes",
           std::isfinite(s.mean_return) ? nlohmann::json(s.mean_return) : nlohmann::json(nullptr)}};
}

void print_part(const std::string& label, const CollectionStats& s, double seconds) {
  std::cout << label << ": " << s.transitions << " transitions in " << s.episodes << " episodes"
            << (s.cut_episodes ? " (the last cut short)" : "") << ", mean return " << std::fixed
            << std::setprecision(2) << s.mean_return << " over whole episodes ("
            << std::setprecision(1) << seconds << " s)\n";
  std::cout << std::defaultfloat << std::setprecision(6);
}

void run_collect(const CollectOptions& o) {
  const std::unique_ptr<Env> env = make_env(o.env);
  if (o.transitions < 0 || o.random_transitions < 0 || o.transitions + o.random_transitions < 1) {
    throw std::invalid_argument(
        "--transitions and --random-transitions must be >= 0 and not both "
        "0");
  }
  if (o.num_envs < 1) throw std::invalid_argument("--num-envs must be at least 1");
  const fs::path out = o.out;
  if (!o.force && fs::exists(out / "data" / "main_data.hdf5")) {
    throw std::runtime_error("--out " + out.string() +
                             " already holds a dataset; choose another folder or pass --force");
  }
  // Parse the behaviour policy before any work, so a typo fails at once.
  std::unique_ptr<BatchPolicy> behavior =
      make_batch_policy(o.behavior, o.env, o.num_envs, o.random_action_prob);
  std::unique_ptr<BatchPolicy> random = make_batch_policy("random", o.env, o.num_envs);
  // A collection takes minutes: a second one into the same folder is refused, not interleaved.
  const RunFolderLock lock(out, "--out");

  std::vector<Episode> episodes;
  nlohmann::json parts = nlohmann::json::array();
  std::uint64_t next_seed = o.seed;
  auto collect_part = [&](BatchPolicy& policy, const std::string& spec, std::int64_t count,
                          const std::string& label) {
    if (count == 0) return;
    const auto start = std::chrono::steady_clock::now();
    CollectedEpisodes part = collect_episodes(o.env, policy, count, next_seed);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const CollectionStats stats = collection_stats(part);
    print_part(label, stats, seconds);
    parts.push_back(part_json(spec, next_seed, stats));
    next_seed += static_cast<std::uint64_t>(part.episodes.size());
    for (Episode& e : part.episodes) episodes.push_back(std::move(e));
  };
  const std::string behavior_spec =
      o.behavior.starts_with("ppo:")
          ? o.behavior + " with random actions " + format_probability(o.random_action_prob)
          : o.behavior;
  collect_part(*behavior, behavior_spec, o.transitions, "behaviour " + behavior_spec);
  collect_part(*random, "random", o.random_transitions, "random");

  MinariMetadata meta;
  meta.dataset_id = o.dataset_id.empty() ? default_dataset_id(o.env) : o.dataset_id;
  meta.env_id = o.env;
  meta.obs_dim = env->observation_dim();
  meta.num_actions = env->num_actions();
  fs::create_directories(out);
  save_minari(out, episodes, meta);
  double total = 0;
  for (const Episode& e : episodes) total += episode_return(e);
  const double mean = total / static_cast<double>(episodes.size());
  const nlohmann::json record = {{"dataset_id", meta.dataset_id},
                                 {"env_id", o.env},
                                 {"seed", o.seed},
                                 {"transitions", o.transitions + o.random_transitions},
                                 {"episodes", episodes.size()},
                                 {"mean_episode_return", mean},
                                 {"parts", parts}};
  write_file_atomically(out / "collection.json", record.dump(2) + "\n");
  std::cout << "wrote " << out.string() << ": " << o.transitions + o.random_transitions
            << " transitions, " << episodes.size() << " episodes, mean episode return "
            << std::fixed << std::setprecision(2) << mean
            << " (all episodes, as in its metadata)\n";
}

}  // namespace

void register_collect_command(CLI::App& app) {
  auto o = std::make_shared<CollectOptions>();
  CLI::App* cmd = app.add_subcommand(
      "collect", "Collect a Minari dataset: behaviour-policy transitions plus random ones");
  cmd->add_option("--env", o->env, "CartPole-v1, Acrobot-v1 or LunarLander-v3")->required();
  cmd->add_option("--behavior", o->behavior,
                  "Behaviour policy: ppo:FILE (from 'gladius ppo'; mixed with "
                  "--random-action-prob), heuristic:EPS, heuristic or random")
      ->required();
  add_number_option(cmd, "--transitions", o->transitions,
                    "Transitions of the behaviour policy (default 700000)");
  add_number_option(cmd, "--random-transitions", o->random_transitions,
                    "Transitions of the uniform random policy (default 300000)");
  cmd->add_option("--out", o->out, "Dataset folder (Minari layout)")->required();
  add_number_option(cmd, "--seed", o->seed, "Episode k starts from reset(seed + k) (default 0)");
  add_number_option(cmd, "--random-action-prob", o->random_action_prob,
                    "Per-step probability of a uniform random action in ppo:FILE rollouts "
                    "(default 0.3, the paper's)");
  add_number_option(cmd, "--num-envs", o->num_envs,
                    "Environment copies stepped together (default 16)");
  cmd->add_option("--dataset-id", o->dataset_id,
                  "Minari dataset id (default gladius/<env>-medium-v0)");
  cmd->add_flag("--force", o->force, "Overwrite a dataset already in --out");
  cmd->callback([o] { run_collect(*o); });
}

}  // namespace gladius::cli
