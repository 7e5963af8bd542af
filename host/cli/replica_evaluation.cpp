// The evaluation of a trainer's replicas from a host copy of their networks.
#include "host/cli/replica_evaluation.hpp"

#include <memory>
#include <utility>

namespace gladius::cli {

PolicySnapshot snapshot_policies(Backend& backend, const Trainer& trainer) {
  PolicySnapshot s{trainer.q_layout(), trainer.q_params(), {}, {}, std::nullopt, {}};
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
  std::optional<SupportFilter> filter;
  if (snapshot.behavior_spec) {
    filter = SupportFilter{*snapshot.behavior_spec, snapshot.behavior_params, snapshot.tau};
  }
  const auto policy =
      make_replica_q_policy(*cpu, snapshot.q_layout, snapshot.q_params, kind, snapshot.lambdas,
                            episodes, filter ? &*filter : nullptr);
  return evaluate_replica_policies(env, *policy, static_cast<int>(snapshot.lambdas.size()),
                                   episodes, eval_seed);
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
