// gladius eval: mean, std, min and max episode return and mean length of a policy in an
// environment: a trained Q network's greedy or softmax policy, a reference policy, or PPO.
// Episode i starts from reset(seed + i), so the numbers are a pure function of the seed.
#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "host/cli/cli_parsing.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/number_options.hpp"
#include "host/cli/replica_checkpoint.hpp"

namespace gladius::cli {
namespace {

struct EvalOptions {
  std::string env, policy, checkpoint, backend = "cpu", ensemble;
  int episodes = 10;
  std::uint64_t seed = 0;
  std::optional<int> replica;
  int num_envs = 64;
  std::optional<float> lambda, support_filter;
  bool json = false;
};

void run_eval(const EvalOptions& o) {
  if (o.episodes < 1) throw std::invalid_argument("--episodes must be at least 1");
  if (o.num_envs < 1) throw std::invalid_argument("--num-envs must be at least 1");
  make_env(o.env);  // an unknown id fails first, naming the known ones
  const int slots = std::min(o.episodes, o.num_envs);
  const bool q_policy = o.policy == "greedy" || o.policy == "softmax";
  std::unique_ptr<Backend> backend;
  std::unique_ptr<BatchPolicy> policy;
  std::string described = o.policy;
  if (q_policy) {
    if (o.checkpoint.empty()) {
      throw std::invalid_argument("--policy " + o.policy +
                                  " acts on a trained Q network: pass --checkpoint FILE or a run "
                                  "folder written by 'gladius train'");
    }
    if (o.replica && !o.ensemble.empty()) {
      throw std::invalid_argument(
          "--replica and --ensemble both choose what acts: pass one (--ensemble's first replica "
          "gives lambda and the behaviour filter)");
    }
    const ReplicaCheckpoint loaded = load_replica_checkpoint(o.checkpoint, o.replica.value_or(0));
    const Checkpoint& c = loaded.checkpoint;
    const std::filesystem::path& file = loaded.file;
    const NetworkState& acting = c.acting_network();
    check_q_network_fits(acting.spec, o.env, file.string());
    // An ensemble acts on the mean Q of its members (their acting networks); the first member
    // stands in for the others wherever one replica's settings are needed. A run trained with
    // --ensemble K acts as its first K replicas unless a flag says otherwise, as its training
    // evaluations did.
    const int trained_members = c.common().ensemble;
    std::vector<int> members;
    if (!o.ensemble.empty()) {
      members = parse_replica_selection(o.ensemble, "--ensemble", c.replicas(), file.string());
    } else if (o.replica || trained_members == 1) {
      members = {o.replica.value_or(0)};
    } else {
      for (int m = 0; m < trained_members; ++m) members.push_back(m);
    }
    const int replica = members.front();
    std::vector<float> q_params;
    for (int m : members) {
      const std::vector<float> p = acting.replica_params(m);
      q_params.insert(q_params.end(), p.begin(), p.end());
    }
    const ReplicaConfig& trained = c.common().replicas.at(replica);
    const float lambda = o.lambda.value_or(trained.lambda);
    // The behaviour filter: the replica's own threshold unless --support-filter names another,
    // which needs the behaviour network that training with the filter stores.
    const float tau = o.support_filter.value_or(trained.support_filter);
    if (!(tau >= 0.0f && tau <= 1.0f)) {
      throw std::invalid_argument("--support-filter must lie in [0, 1] (0: off)");
    }
    const NetworkState* behavior = c.state.find_network("behavior");
    if (tau > 0.0f && behavior == nullptr) {
      throw std::invalid_argument(
          file.string() +
          " holds no behaviour network: the run was trained without "
          "--support-filter, so there is nothing to filter with; retrain with --support-filter "
          "TAU, or evaluate with --support-filter 0");
    }
    std::vector<float> behavior_params;
    std::optional<SupportFilter> filter;
    if (tau > 0.0f) {
      behavior_params = behavior->replica_params(replica);
      filter = SupportFilter{behavior->spec, behavior_params, {tau}};
    }
    backend = make_backend(o.backend);
    policy =
        make_q_policy(*backend, MlpLayout(acting.spec), q_params, parse_q_policy_kind(o.policy),
                      lambda, slots, filter ? &*filter : nullptr, static_cast<int>(members.size()));
    std::string which = "replica " + std::to_string(replica);
    if (!o.ensemble.empty() || members.size() > 1) {
      which = "replicas ";
      for (std::size_t i = 0; i < members.size(); ++i)
        which += (i ? "," : "") + std::to_string(members[i]);
    }
    described = policy->name() + " of " + which + " in " + file.string() + " (iteration " +
                std::to_string(c.iteration()) + ")";
  } else {
    if (!o.checkpoint.empty()) {
      throw std::invalid_argument(
          "--checkpoint is read by --policy greedy or softmax only, not "
          "by --policy " +
          o.policy);
    }
    if (o.lambda) throw std::invalid_argument("--lambda applies to --policy softmax only");
    if (o.support_filter) {
      throw std::invalid_argument("--support-filter applies to --policy greedy or softmax only");
    }
    if (!o.ensemble.empty()) {
      throw std::invalid_argument("--ensemble applies to --policy greedy or softmax only");
    }
    policy = make_batch_policy(o.policy, o.env, slots);
  }
  const EvaluationSummary s = evaluate_policy(o.env, *policy, o.episodes, o.seed);
  if (o.json) {
    const nlohmann::json j = {{"mean", s.mean},
                              {"std", s.std},
                              {"min", s.min},
                              {"max", s.max},
                              {"mean_length", s.mean_length},
                              {"episodes", s.episodes}};
    std::cout << j.dump() << "\n";
    return;
  }
  std::cout << o.env << ": " << described << ", " << s.episodes << " episodes from seed " << o.seed
            << "\n"
            << std::fixed << std::setprecision(2) << "mean " << s.mean << "  std " << s.std
            << "  min " << s.min << "  max " << s.max << "  mean_length " << s.mean_length << "\n";
}

}  // namespace

void register_eval_command(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* cmd = app.add_subcommand(
      "eval", "Evaluate a policy: mean, std, min, max return and mean length over episodes");
  cmd->add_option("--env", o->env, "CartPole-v1, Acrobot-v1 or LunarLander-v3")->required();
  cmd->add_option("--policy", o->policy,
                  "greedy | softmax (a trained Q, needs --checkpoint), random, heuristic, "
                  "heuristic:EPS (random action with probability EPS), ppo:FILE (from 'gladius "
                  "ppo', sampled)")
      ->required();
  add_number_option(cmd, "--episodes", o->episodes, "Episodes to run (default 10)");
  add_number_option(cmd, "--seed", o->seed, "Episode i starts from reset(seed + i) (default 0)");
  cmd->add_option("--checkpoint", o->checkpoint, "Checkpoint file, or a run folder (its latest)");
  add_number_option(cmd, "--replica", o->replica,
                    "Which replica of the checkpoint acts, alone (default 0; a run trained "
                    "with --ensemble K: its first K replicas together)");
  cmd->add_option("--ensemble", o->ensemble,
                  "Act on the mean Q of these replicas of the checkpoint (comma-separated, or "
                  "all), instead of one replica's Q; lambda and the behaviour filter are the "
                  "first one's");
  add_number_option(cmd, "--lambda", o->lambda,
                    "Softmax temperature (default: the replica's training lambda)");
  add_number_option(cmd, "--support-filter", o->support_filter,
                    "Act only with actions the behaviour network gives at least this share of "
                    "its most likely action's probability (default: the replica's training "
                    "value; needs a run trained with --support-filter)");
  cmd->add_option("--backend", o->backend, "cpu or cuda: where the Q network runs")
      ->check(CLI::IsMember({"cpu", "cuda"}));
  add_number_option(cmd, "--num-envs", o->num_envs,
                    "Environment copies run at once, their Q values in one forward (default 64)");
  cmd->add_flag("--json", o->json,
                "Print one JSON object: mean, std, min, max, mean_length, episodes");
  cmd->callback([o] { run_eval(*o); });
}

}  // namespace gladius::cli
