// Each replica's current Q policy evaluated in an environment, shared by `gladius train` and
// `gladius sweep` so that their eval_return numbers mean the same thing.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/off_gladius_config.hpp"

namespace gladius::cli {

// Every replica plays the same episodes (seeds eval_seed + i), so rows at different iterations
// and different replicas compare like with like.
template <class Trainer>
std::vector<EvaluationSummary> evaluate_replicas(Backend& backend, const Trainer& trainer,
                                                 const OffGladiusConfig& config,
                                                 const std::string& env, QPolicyKind kind,
                                                 int episodes, std::uint64_t eval_seed) {
  std::vector<EvaluationSummary> out;
  for (int r = 0; r < trainer.replicas(); ++r) {
    const ReplicaState state = trainer.state(r);
    const auto policy =
        make_q_policy(backend, trainer.q_layout(), state.q_params, kind,
                      config.replicas[static_cast<std::size_t>(r)].lambda, episodes);
    out.push_back(evaluate_policy(env, *policy, episodes, eval_seed));
  }
  return out;
}

}  // namespace gladius::cli
