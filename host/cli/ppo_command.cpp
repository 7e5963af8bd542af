// gladius ppo: train the PPO behaviour policy of the paper's data on the CPU and save it for
// 'gladius collect --behavior ppo:FILE' and 'gladius eval --policy ppo:FILE'.
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "gladius/ppo.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/number_options.hpp"

namespace gladius::cli {
namespace {

struct PpoOptions {
  std::string env, out;
  std::optional<double> target_return;
  std::optional<std::int64_t> max_steps;
  std::uint64_t seed = 0;
  bool quiet = false;
};

void run_ppo(const PpoOptions& o) {
  PpoConfig c;
  c.env_id = o.env;
  c.target_return = o.target_return.value_or(PpoConfig::default_target(o.env));
  c.max_steps = o.max_steps.value_or(PpoConfig::default_max_steps(o.env));
  c.seed = o.seed;
  c.validate();
  std::cout
      << "training PPO on " << c.env_id
      << " (ReLU 64,64 policy and value networks, SB3 defaults) until the mean return of the last "
      << c.window << " episodes reaches " << c.target_return << " or " << c.max_steps << " steps\n";
  const PpoPolicyFile policy = train_ppo(c, [&](const PpoProgress& p) {
    if (o.quiet) return;
    std::cout << "steps " << p.steps << "  episodes " << p.episodes << "  mean return (last "
              << c.window << ") " << std::fixed << std::setprecision(2) << p.recent_mean_return
              << "  " << std::setprecision(1) << p.seconds << " s\n";
    std::cout << std::defaultfloat << std::setprecision(6);
  });
  save_ppo_policy(o.out, policy);
  std::cout << (policy.reached_target ? "reached the target "
                                      : "stopped at --max-steps below the "
                                        "target ")
            << c.target_return << " after " << policy.steps << " steps and " << policy.episodes
            << " episodes: mean return of the last " << c.window << " episodes "
            << policy.recent_mean_return << "\nwrote " << o.out << "\n";
}

}  // namespace

void register_ppo_command(CLI::App& app) {
  auto o = std::make_shared<PpoOptions>();
  CLI::App* cmd = app.add_subcommand(
      "ppo", "Train a PPO behaviour policy (stable-baselines3 defaults, ReLU 64,64 networks, CPU)");
  cmd->add_option("--env", o->env, "CartPole-v1, Acrobot-v1 or LunarLander-v3")->required();
  add_number_option(cmd, "--target-return", o->target_return,
                    "Stop when the mean return of the last 20 episodes reaches this. Defaults, "
                    "sub-optimal on purpose (solved is 475 / -100 / 200): CartPole-v1 200, "
                    "Acrobot-v1 -150, LunarLander-v3 50");
  cmd->add_option("--out", o->out, "Policy file to write")->required();
  add_number_option(cmd, "--max-steps", o->max_steps,
                    "Environment steps at most (default 300000; LunarLander-v3 1000000)");
  add_number_option(cmd, "--seed", o->seed, "Seed of the environment, initialisation and sampling");
  cmd->add_flag("--quiet", o->quiet, "Print only the result, not every rollout");
  cmd->callback([o] { run_ppo(*o); });
}

}  // namespace gladius::cli
