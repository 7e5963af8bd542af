// gladius collect: an offline dataset the paper's way (Section 7): transitions of a behaviour
// policy then uniform-random ones (700k + 300k by default), whole episodes with the last of each
// part cut so the counts are exact, written in the Minari layout with the env id and the mean
// episode return in its metadata, and DIR/collection.json recording how it was made.
//
// Episodes are numbered across the dataset: behaviour episode k starts from reset(seed + k), and
// the random part continues the numbering, so the whole dataset is a pure function of the seed.
//
// The dataset is written as minari.create_dataset_from_buffers writes one (DESIGN.md section 7):
// the environment's real observation space, each episode's seed, the metadata `minari show`
// displays; --dataset-id without --out places it under the Minari datasets folder, so that
// minari.load_dataset(id) finds it.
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
#include <vector>

#include "gladius/collection.hpp"
#include "gladius/dataset.hpp"
#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/version.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/invocation.hpp"
#include "host/cli/number_options.hpp"
#include "host/cli/run_folder.hpp"
#include "host/core/atomic_file.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

struct CollectOptions {
  std::string env, behavior, out, dataset_id;
  std::string algorithm_name, code_permalink, description;
  std::vector<std::string> author, author_email;
  std::int64_t transitions = 700000;
  std::int64_t random_transitions = 300000;
  std::uint64_t seed = 0;
  double random_action_prob = 0.3;
  int num_envs = 16;
  bool force = false;
};

std::string format_probability(double p) {
  std::ostringstream text;
  text << p;
  return text.str();
}

// "cartpole" for CartPole-v1: Minari's environment part of an id.
std::string env_name(const std::string& env_id) {
  std::string name = env_id.substr(0, env_id.rfind("-v"));
  for (char& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return name;
}

// What the behaviour part is: "ppo", "heuristic" or "random".
std::string behavior_kind(const std::string& behavior) {
  if (behavior.starts_with("ppo:")) return "ppo";
  if (behavior.starts_with("heuristic")) return "heuristic";
  return "random";
}

bool all_random(const CollectOptions& o) {
  return o.transitions == 0 || behavior_kind(o.behavior) == "random";
}

// Says what the data is: gladius/cartpole/ppo-mixed-v0 for the paper's PPO + random mix,
// gladius/cartpole/random-v0 for uniform-random data, gladius/cartpole/heuristic-v0 for the
// noisy controller alone.
std::string default_dataset_id(const CollectOptions& o) {
  std::string kind = all_random(o) ? "random" : behavior_kind(o.behavior);
  if (!all_random(o) && o.random_transitions > 0) kind += "-mixed";
  return "gladius/" + env_name(o.env) + "/" + kind + "-v0";
}

// The behaviour policy in words, without a file's path.
std::string behavior_words(const CollectOptions& o) {
  const std::string kind = behavior_kind(o.behavior);
  if (kind == "ppo") {
    return "a PPO policy (gladius ppo) with random actions of probability " +
           format_probability(o.random_action_prob);
  }
  if (kind == "heuristic") {
    const std::size_t colon = o.behavior.find(':');
    return "the environment's heuristic controller" +
           (colon == std::string::npos
                ? std::string()
                : " with random actions of probability " + o.behavior.substr(colon + 1));
  }
  return "the uniform random policy";
}

std::string default_algorithm_name(const CollectOptions& o) {
  if (all_random(o)) return "uniform random policy";
  std::string name = behavior_words(o);
  if (o.random_transitions > 0) name += ", then the uniform random policy";
  return name;
}

std::string default_description(const CollectOptions& o, std::size_t episodes) {
  std::ostringstream text;
  text << o.env << ", " << o.transitions + o.random_transitions << " transitions in " << episodes
       << " episodes";
  if (o.transitions > 0 && o.random_transitions > 0) {
    text << ": " << o.transitions << " from " << behavior_words(o) << ", then "
         << o.random_transitions << " from the uniform random policy (the Off-GLADIUS paper's "
         << "mixed dataset, Section 7)";
  } else {
    text << " from " << (o.transitions > 0 ? behavior_words(o) : "the uniform random policy");
  }
  text << ". Collected by gladius " << GLADIUS_VERSION_STRING << " collect with seed " << o.seed
       << ": episode k starts from reset(" << o.seed << " + k); the last episode of each part is "
       << "cut (truncated) so the counts are exact.";
  return text.str();
}

// Where the dataset goes: --out, or the id's folder under the Minari datasets folder.
fs::path dataset_folder(const CollectOptions& o) {
  if (!o.out.empty()) return o.out;
  if (o.dataset_id.empty()) {
    throw std::invalid_argument(
        "collect needs --out DIR (a dataset folder) or --dataset-id ID (a dataset in the Minari "
        "datasets folder, " +
        minari_datasets_path().string() + ")");
  }
  return minari_datasets_path() / o.dataset_id;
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
  if (!o.dataset_id.empty()) check_minari_dataset_id(o.dataset_id);
  if (o.transitions < 0 || o.random_transitions < 0 || o.transitions + o.random_transitions < 1) {
    throw std::invalid_argument(
        "--transitions and --random-transitions must be >= 0 and not both "
        "0");
  }
  if (o.num_envs < 1) throw std::invalid_argument("--num-envs must be at least 1");
  const fs::path out = dataset_folder(o);
  if (!o.force && fs::exists(out / "data" / "main_data.hdf5")) {
    throw std::runtime_error((o.out.empty() ? "--dataset-id " + o.dataset_id + ": " : "--out ") +
                             out.string() + " already holds a dataset; choose another " +
                             (o.out.empty() ? "id" : "folder") + " or pass --force");
  }
  // Parse the behaviour policy before any work, so a typo fails at once.
  std::unique_ptr<BatchPolicy> behavior =
      make_batch_policy(o.behavior, o.env, o.num_envs, o.random_action_prob);
  std::unique_ptr<BatchPolicy> random = make_batch_policy("random", o.env, o.num_envs);
  // A collection takes minutes: a second one into the same folder is refused, not interleaved.
  const RunFolderLock lock(out, o.out.empty() ? "--dataset-id" : "--out");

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
  meta.dataset_id = o.dataset_id.empty() ? default_dataset_id(o) : o.dataset_id;
  meta.env_id = o.env;
  meta.obs_dim = env->observation_dim();
  meta.num_actions = env->num_actions();
  for (float v : env->observation_low()) meta.obs_low.push_back(v);
  for (float v : env->observation_high()) meta.obs_high.push_back(v);
  meta.algorithm_name = o.algorithm_name.empty() ? default_algorithm_name(o) : o.algorithm_name;
  meta.description =
      o.description.empty() ? default_description(o, episodes.size()) : o.description;
  meta.author = o.author;
  meta.author_email = o.author_email;
  meta.code_permalink = o.code_permalink;
  fs::create_directories(out);
  // A dataset in the Minari datasets folder sits in its namespaces as minari's own would.
  if (o.out.empty()) write_minari_namespaces(minari_datasets_path(), o.dataset_id);
  save_minari(out, episodes, meta);
  double total = 0;
  for (const Episode& e : episodes) total += episode_return(e);
  const double mean = total / static_cast<double>(episodes.size());
  const nlohmann::json record = {{"dataset_id", meta.dataset_id},
                                 {"gladius_version", GLADIUS_VERSION_STRING},
                                 {"command_line", invocation_arguments()},
                                 {"started_at", invocation_started_at()},
                                 {"behavior", o.behavior},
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
  cmd->add_option("--out", o->out,
                  "Dataset folder (Minari layout; default: the --dataset-id folder under "
                  "MINARI_DATASETS_PATH, else ~/.minari/datasets)");
  add_number_option(cmd, "--seed", o->seed, "Episode k starts from reset(seed + k) (default 0)");
  add_number_option(cmd, "--random-action-prob", o->random_action_prob,
                    "Per-step probability of a uniform random action in ppo:FILE rollouts "
                    "(default 0.3, the paper's)");
  add_number_option(cmd, "--num-envs", o->num_envs,
                    "Environment copies stepped together (default 16)");
  cmd->add_option("--dataset-id", o->dataset_id,
                  "Minari dataset id, [namespace/]name-v<N>; without --out the dataset goes to "
                  "its folder under the Minari datasets folder (default id: "
                  "gladius/<env>/ppo-mixed-v0, heuristic-mixed-v0 or random-v0, after the data)");
  cmd->add_option("--algorithm-name", o->algorithm_name,
                  "Metadata algorithm_name (default: the behaviour policy in words)");
  cmd->add_option("--author", o->author, "Metadata author (repeat for several)");
  cmd->add_option("--author-email", o->author_email, "Metadata author_email (repeat for several)");
  cmd->add_option("--code-permalink", o->code_permalink,
                  "Metadata code_permalink: a link to the code that made the data");
  cmd->add_option("--description", o->description,
                  "Metadata description (default: what the data is and how it was collected)");
  cmd->add_flag("--force", o->force, "Overwrite a dataset already in --out");
  cmd->callback([o] { run_collect(*o); });
}

}  // namespace gladius::cli
