// gladius tabular: a random tabular MDP as a Minari dataset, with its exact soft-optimal Q*, so
// that a user can check a training run against the truth (the README's quick start).
//
// Writes DIR/data/main_data.hdf5 and DIR/metadata.json (the dataset), DIR/states.csv (the
// one-hot observation of every state), DIR/q_star.csv (Q* of the dataset's counted model, one
// row per state) and DIR/train.toml (settings under which Off-GLADIUS converges on it).
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "gladius/dataset.hpp"
#include "gladius/tabular_mdp.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/number_options.hpp"
#include "host/core/atomic_file.hpp"

namespace gladius::cli {
namespace {

struct TabularOptions {
  std::string out;
  int states = 6, actions = 3, episodes = 800, horizon = 8;
  double gamma = 0.8, lambda = 1.0;
  std::uint64_t seed = 2024;
  bool force = false;
};

// The files `gladius tabular` writes into its folder.
constexpr const char* kTabularOutputs[] = {"data/main_data.hdf5", "data/metadata.json",
                                           "states.csv", "q_star.csv", "train.toml"};

// A dataset is someone's data: an earlier one is replaced only on --force (DESIGN.md section 13).
void check_tabular_out(const std::filesystem::path& out, bool force) {
  if (force) return;
  for (const char* name : kTabularOutputs) {
    std::error_code ec;
    if (std::filesystem::exists(out / name, ec)) {
      throw std::runtime_error("--out " + out.string() + " already holds a dataset (" +
                               (out / name).string() +
                               "); choose another folder or pass --force to replace it");
    }
  }
}

void run_tabular(const TabularOptions& o) {
  if (o.states < 2 || o.actions < 2 || o.episodes < 1 || o.horizon < 1) {
    throw std::invalid_argument(
        "--states and --actions must be at least 2, --episodes and --horizon at least 1");
  }
  if (!(o.gamma >= 0 && o.gamma < 1) || !(o.lambda > 0)) {
    throw std::invalid_argument("--gamma must be in [0, 1) and --lambda positive");
  }
  const std::filesystem::path out = o.out;
  check_tabular_out(out, o.force);
  const TabularMdp mdp = TabularMdp::random(o.states, o.actions, o.seed, 0.1, 0.0);
  const auto episodes = sample_tabular_episodes(mdp, o.episodes, o.horizon, o.seed + 1);
  const Dataset data = flatten_episodes(episodes, o.states, o.actions);
  const auto q_star =
      soft_value_iteration(TabularMdp::empirical(data, o.states, o.actions), o.gamma, o.lambda);
  MinariMetadata meta;
  meta.dataset_id =
      "gladius/tabular-" + std::to_string(o.states) + "x" + std::to_string(o.actions) + "-v0";
  meta.obs_dim = o.states;
  meta.num_actions = o.actions;
  save_minari(out, episodes, meta);

  std::ostringstream states, qs;
  qs << std::setprecision(9);
  for (int a = 0; a < o.actions; ++a) qs << (a ? "," : "") << "q_star" << a;
  qs << "\n";
  for (int s = 0; s < o.states; ++s) {
    for (int k = 0; k < o.states; ++k) states << (k ? "," : "") << (k == s ? 1 : 0);
    states << "\n";
    for (int a = 0; a < o.actions; ++a) {
      qs << (a ? "," : "") << q_star[static_cast<std::size_t>(s) * o.actions + a];
    }
    qs << "\n";
  }
  write_file_atomically(out / "states.csv", states.str());
  write_file_atomically(out / "q_star.csv", qs.str());
  std::ostringstream toml;
  toml << "# Off-GLADIUS on this tabular dataset: a linear (tabular) Q and xi, the theory's\n"
       << "# inverse-time step sizes lr_t = c1 / (c2 + t).\n"
       << "gamma = " << o.gamma << "\nlambda = " << o.lambda << "\n"
       << "hidden = []\nbatch = 1024\nxi_steps = 5\niterations = 6000\nlog_every = 1000\n"
       << "schedule = \"inverse_time\"\nschedule_c2 = 250.0\nlr_q = 5.0\nlr_xi = 10.0\n"
       << "seed = 1\n";
  write_file_atomically(out / "train.toml", toml.str());
  std::cout << "wrote a " << o.states << "-state, " << o.actions << "-action dataset of "
            << data.size() << " transitions to " << out.string()
            << " (with states.csv, q_star.csv and train.toml)\n";
}

}  // namespace

void register_tabular_command(CLI::App& app) {
  auto o = std::make_shared<TabularOptions>();
  CLI::App* cmd = app.add_subcommand(
      "tabular", "Write a random tabular MDP dataset with its exact soft-optimal Q*");
  cmd->add_option("--out", o->out, "Dataset folder to write")->required();
  add_number_option(cmd, "--states", o->states, "Number of states");
  add_number_option(cmd, "--actions", o->actions, "Number of actions");
  add_number_option(cmd, "--episodes", o->episodes, "Episodes of the uniform random policy");
  add_number_option(cmd, "--horizon", o->horizon, "Time limit of each episode (truncation)");
  add_number_option(cmd, "--gamma", o->gamma, "Discount factor of Q*");
  add_number_option(cmd, "--lambda", o->lambda, "Temperature of Q*");
  add_number_option(cmd, "--seed", o->seed, "Seed of the MDP and its episodes");
  cmd->add_flag("--force", o->force, "Replace a dataset already in --out");
  cmd->callback([o] { run_tabular(*o); });
}

}  // namespace gladius::cli
