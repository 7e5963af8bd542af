// Each replica's current acting policy evaluated in an environment, shared by `gladius train`
// and `gladius sweep` so that their eval_return numbers mean the same thing.
#pragma once

#include <cstdint>
#include <future>
#include <optional>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/mlp.hpp"
#include "gladius/trainer.hpp"

namespace gladius::cli {

// What an evaluation reads of a trainer, copied to the host at the evaluation point: every
// replica's acting Q network, its lambda (softmax evaluation) and behaviour-filter threshold, the
// behaviour networks where the trainer has them, and how many consecutive replicas act as one
// policy (TrainerConfig::ensemble). The trainer may go on training once it is taken
// (docs/DESIGN.md section 13).
struct PolicySnapshot {
  MlpLayout q_layout;
  std::vector<float> q_params;  // replicas x q_layout.stride()
  std::vector<float> lambdas;   // per replica
  std::vector<float> tau;       // per replica; 0: no filter
  std::optional<MlpSpec> behavior_spec;
  std::vector<float> behavior_params;  // replicas x the behaviour layout's stride, or empty
  int members = 1;                     // replicas per acting policy
};

// Waits for `backend` (the copies are synchronous).
PolicySnapshot snapshot_policies(Backend& backend, const Trainer& trainer);

// One summary per acting policy: per replica, or with an ensemble per K consecutive replicas,
// which act on their mean Q with the first member's lambda and behaviour filter (docs/DESIGN.md
// section 12.9). Every policy plays the same episodes (seeds eval_seed + i), so rows at
// different iterations and different replicas compare like with like. All replicas' episodes run
// together, one forward over every replica per environment step (evaluate_replica_policies). The
// forwards run on a one-thread CPU backend of the call's own, never on the trainer's: the call may
// run on another thread while the trainer's backend trains, and the returns are the same whichever
// backend trained.
std::vector<EvaluationSummary> evaluate_snapshot(const PolicySnapshot& snapshot,
                                                 const std::string& env, QPolicyKind kind,
                                                 int episodes, std::uint64_t eval_seed);

// --eval-overlap: "on", "off", or "auto" (on for every backend but the CPU one, whose training
// needs the cores).
bool evaluates_beside(const std::string& eval_overlap, const Backend& backend);

// evaluate_snapshot on a host thread of its own (std::async), which owns the snapshot.
// The per-replica row of per-policy summaries: an acting policy's result sits on its first
// member's replica; the other members' entries stay empty, so that every result is counted
// once wherever rows are averaged over replicas.
std::vector<std::optional<EvaluationSummary>> summaries_by_replica(
    const std::vector<EvaluationSummary>& per_policy, int members);

std::future<std::vector<EvaluationSummary>> start_evaluation(PolicySnapshot snapshot,
                                                             std::string env, QPolicyKind kind,
                                                             int episodes, std::uint64_t eval_seed);

}  // namespace gladius::cli
