// The evaluation of a trainer's replicas from a host copy of their networks.
#include "host/cli/replica_evaluation.hpp"

#include <memory>
#include <utility>

namespace gladius::cli {

PolicySnapshot snapshot_policies(Backend& backend, const Trainer& trainer) {
  PolicySnapshot s{trainer.q_layout(),
                   trainer.q_params(),
                   {},
                   {},
                   std::nullopt,
                   {},
                   trainer.common_config().ensemble};
  for (const ReplicaConfig& rc : trainer.common_config().replicas) {
    s.lambdas.push_back(rc.lambda);
    s.tau.push_back(rc.support_filter);
  }
  // With the behaviour filter, each replica acts within the actions its behaviour network admits.
  for (const Network* network : trainer.networks()) {
    if (network->name != "behavior") continue;
    s.behavior_spec = network->layout.spec();
    s.behavior_params.resize(network->total());
    backend.copy_to_host(s.behavior_params.data(), network->params.data(),
                         s.behavior_params.size() * sizeof(float));
  }
  return s;
}

std::vector<EvaluationSummary> evaluate_snapshot(const PolicySnapshot& snapshot,
                                                 const std::string& env, QPolicyKind kind,
                                                 int episodes, std::uint64_t eval_seed) {
  const std::unique_ptr<Backend> cpu = make_cpu_backend(1);
  const auto members = static_cast<std::size_t>(snapshot.members);
  const std::size_t policies = snapshot.lambdas.size() / members;
  // An ensemble's lambda and behaviour filter are its first member's (validate() made the
  // members alike in both).
  std::vector<float> lambdas, tau, behavior_params;
  const std::size_t behavior_stride =
      snapshot.behavior_spec ? MlpLayout(*snapshot.behavior_spec).stride() : 0;
  for (std::size_t p = 0; p < policies; ++p) {
    const std::size_t first = p * members;
    lambdas.push_back(snapshot.lambdas[first]);
    tau.push_back(snapshot.tau[first]);
    if (snapshot.behavior_spec) {
      const auto begin =
          snapshot.behavior_params.begin() + static_cast<std::ptrdiff_t>(first * behavior_stride);
      behavior_params.insert(behavior_params.end(), begin,
                             begin + static_cast<std::ptrdiff_t>(behavior_stride));
    }
  }
  std::optional<SupportFilter> filter;
  if (snapshot.behavior_spec) {
    filter = SupportFilter{*snapshot.behavior_spec, behavior_params, tau};
  }
  const auto policy =
      make_replica_q_policy(*cpu, snapshot.q_layout, snapshot.q_params, kind, lambdas, episodes,
                            filter ? &*filter : nullptr, snapshot.members);
  return evaluate_replica_policies(env, *policy, static_cast<int>(policies), episodes, eval_seed);
}

std::vector<std::optional<EvaluationSummary>> summaries_by_replica(
    const std::vector<EvaluationSummary>& per_policy, int members) {
  std::vector<std::optional<EvaluationSummary>> row(per_policy.size() *
                                                    static_cast<std::size_t>(members));
  for (std::size_t p = 0; p < per_policy.size(); ++p) {
    row[p * static_cast<std::size_t>(members)] = per_policy[p];
  }
  return row;
}

bool evaluates_beside(const std::string& eval_overlap, const Backend& backend) {
  return eval_overlap == "on" || (eval_overlap == "auto" && backend.kind() != BackendKind::kCpu);
}

std::future<std::vector<EvaluationSummary>> start_evaluation(PolicySnapshot snapshot,
                                                             std::string env, QPolicyKind kind,
                                                             int episodes,
                                                             std::uint64_t eval_seed) {
  return std::async(std::launch::async, [snapshot = std::move(snapshot), env = std::move(env), kind,
                                         episodes, eval_seed] {
    return evaluate_snapshot(snapshot, env, kind, episodes, eval_seed);
  });
}

}  // namespace gladius::cli
