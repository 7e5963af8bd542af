// Each replica's current acting policy evaluated in an environment, shared by `gladius train`
// and `gladius sweep` so that their eval_return numbers mean the same thing.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/trainer.hpp"

namespace gladius::cli {

// Every replica plays the same episodes (seeds eval_seed + i), so rows at different iterations
// and different replicas compare like with like. All replicas' episodes run together, one
// forward over every replica per environment step (evaluate_replica_policies). Softmax
// evaluation takes each replica's lambda.
inline std::vector<EvaluationSummary> evaluate_replicas(Backend& backend, const Trainer& trainer,
                                                        const std::string& env, QPolicyKind kind,
                                                        int episodes, std::uint64_t eval_seed) {
  std::vector<float> lambdas, tau;
  for (const ReplicaConfig& rc : trainer.common_config().replicas) {
    lambdas.push_back(rc.lambda);
    tau.push_back(rc.support_filter);
  }
  // With the behaviour filter, each replica acts within the actions its behaviour network admits.
  std::optional<SupportFilter> filter;
  std::vector<float> behavior_params;
  for (const Network* network : trainer.networks()) {
    if (network->name != "behavior") continue;
    behavior_params.resize(network->total());
    backend.copy_to_host(behavior_params.data(), network->params.data(),
                         behavior_params.size() * sizeof(float));
    filter = SupportFilter{network->layout.spec(), behavior_params, tau};
  }
  const auto policy =
      make_replica_q_policy(backend, trainer.q_layout(), trainer.q_params(), kind,
                            std::move(lambdas), episodes, filter ? &*filter : nullptr);
  return evaluate_replica_policies(env, *policy, trainer.replicas(), episodes, eval_seed);
}

}  // namespace gladius::cli
