// The settings every algorithm shares (docs/DESIGN.md sections 1.9 and 2.3): the networks'
// shape and initialisation, the batch, the discount, Adam's constants, the run length, the log
// interval and the replicas. An algorithm's own settings live in its config beside this one
// (OffGladiusConfig, CqlConfig, OptiDiceConfig).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "gladius/adam.hpp"
#include "gladius/soft_bellman.hpp"

namespace gladius {

// What one replica (one independent run) owns. Every algorithm reads the seed and lr_q; lr_xi is
// the second network's rate (Off-GLADIUS's xi, OptiDICE's w); lambda is Off-GLADIUS's
// temperature and, for every algorithm, the temperature of softmax evaluation. The stabilisers
// (docs/DESIGN.md section 12) are read by Off-GLADIUS only, all off by default (the paper):
//   debias_weight, huber, abs_residual, debias_cap: the descent loss's DescentShape
//               (gladius/soft_bellman.hpp);
//   grad_clip, weight_decay: the Adam step's (gladius/adam.hpp), for both networks;
//   lr_decay k: lr_t = lr / (1 + k t) for both networks, t the iterations completed before the
//               update (the authors' public code's decay; needs schedule = constant);
//   init_bias, init_bias_from_data: the output biases of Q and xi start at init_bias, or at the
//               dataset's mean reward / (1 - gamma), the value of earning the average reward
//               forever (instead of 0).
// Per replica, so that a grid over them trains in one launch.
struct ReplicaConfig {
  std::uint64_t seed = 0;
  float lr_q = 3e-4f;
  float lr_xi = 3e-3f;
  float lambda = 1.0f;
  float debias_weight = 1.0f;
  float huber = 0.0f;
  bool abs_residual = false;
  float debias_cap = 0.0f;
  float grad_clip = 0.0f;
  float weight_decay = 0.0f;
  float lr_decay = 0.0f;
  float init_bias = 0.0f;
  bool init_bias_from_data = false;
  // Off-GLADIUS: act with the mean of Q's parameters over the last completed averaging window
  // (OffGladiusConfig::average_window) instead of Q's last iterate (docs/DESIGN.md section 12.5).
  bool average_q = false;
  // Off-GLADIUS: act only with actions the dataset takes in the state (discrete BCQ's filter,
  // docs/DESIGN.md section 12.6): argmax Q over the actions b with pi_b(b | s) >= tau *
  // max pi_b, pi_b a behaviour network fitted beside Q. 0 (the paper): plain argmax Q; 1: the
  // behaviour's most likely action. Changes acting only, never what Q and xi train.
  float support_filter = 0.0f;
  bool operator==(const ReplicaConfig&) const = default;

  DescentShape descent_shape() const {
    return DescentShape{debias_weight, huber, abs_residual ? 1 : 0, debias_cap};
  }
};

struct TrainerConfig {
  float gamma = 0.99f;
  int batch = 1024;
  std::int64_t iterations = 20000;
  std::vector<int> hidden = {128, 128};
  // Off-GLADIUS: layer norm in every hidden layer of Q and xi (gladius/mlp.hpp; docs/DESIGN.md
  // section 12.8). Off (the paper) by default; the CPU backend only, for now.
  bool layer_norm = false;
  float init_gain = 1.41421356f;  // orthogonal init gain sqrt(2)
  AdamConfig adam;
  std::int64_t log_every = 1000;
  // One entry per replica; the defaults are one run with seed 0. (Sized, not brace-initialised:
  // GCC 12 warns that an initializer_list member default of a base class may be uninitialised.)
  std::vector<ReplicaConfig> replicas = std::vector<ReplicaConfig>(1);
  // Seed ensembles (docs/DESIGN.md section 12.9): each K = `ensemble` consecutive replicas,
  // alike in every setting but the seed, act as one policy, on the mean of their K acting Q
  // networks, wherever a run is evaluated. 1 (the paper): every replica acts alone. Changes
  // acting only, never what any network trains.
  int ensemble = 1;

  // The policies a run's evaluations act with: replicas.size() / ensemble.
  std::size_t acting_policies() const {
    return replicas.size() / static_cast<std::size_t>(ensemble);
  }

  // Throws std::invalid_argument naming the field, its value and the accepted range.
  void validate() const;
  // The part of validate() that checks `ensemble` against the replicas.
  void check_ensembles() const;
  // Throws std::invalid_argument when the config asks for an Off-GLADIUS-only option that
  // `algo` (its name, for the message) does not have: layer_norm, average_q, support_filter.
  void refuse_off_gladius_options(const char* algo) const;

  // Upper bounds validate() enforces: beyond them the rows one iteration samples no longer fit
  // the int row counts of the backends, and no run of that length would ever finish.
  static constexpr int kMaxBatch = 1 << 24;
  static constexpr std::int64_t kMaxRowsPerIteration = std::int64_t{1} << 30;
  static constexpr std::int64_t kMaxIterations = std::int64_t{1} << 40;
  // More members than any evaluation could run side by side.
  static constexpr int kMaxEnsemble = 1 << 16;
};

}  // namespace gladius
