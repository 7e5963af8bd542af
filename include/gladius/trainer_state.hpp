// A trainer's complete state on the host (docs/DESIGN.md section 7): every network with its
// Adam state, the counters the sampler and Adam read, and the metric sums not yet read. A
// trainer built from the same config and data that restores it continues bit for bit as the
// trainer that exported it would have.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "gladius/mlp.hpp"

namespace gladius {

// One network of every replica. The arrays are replica-major, R x MlpLayout(spec).stride()
// floats each (the device layout, padding included).
struct NetworkState {
  std::string name;  // what the algorithm calls it: "q", "xi", "target", "policy", "nu", "w"
  MlpSpec spec;
  // Whether Adam trains it; a network without (CQL's target) has no moments and no step count.
  bool optimized = true;
  // The network's Adam step count t (docs/DESIGN.md section 1.7), shared by its replicas.
  std::int64_t adam_step = 0;
  std::vector<float> params, adam_m, adam_v;

  std::size_t stride() const { return MlpLayout(spec).stride(); }
  // Replica r's parameters (stride() floats).
  std::vector<float> replica_params(int replica) const;
};

struct TrainerState {
  std::int64_t iteration = 0;  // iterations completed: the sampler's and the schedules' clock
  int replicas = 0;
  // The acting network (the one `gladius q` prints and evaluation plays) first.
  std::vector<NetworkState> networks;
  // The metric sums accumulated since the last read, R x kNumMetrics (gladius/backend.hpp); empty
  // means zero, as just after a read.
  std::vector<float> metric_sums;

  // The network named `name`; throws std::invalid_argument naming the networks it holds.
  const NetworkState& network(std::string_view name) const;
  const NetworkState* find_network(std::string_view name) const;
  // "q, xi": the names, for messages.
  std::string network_names() const;
};

// The first two networks of one replica, as the per-replica view of tests and tools: for
// Off-GLADIUS Q and xi, for CQL Q and its target (zero moments), for OptiDICE the policy and nu.
struct ReplicaState {
  std::vector<float> q_params, q_adam_m, q_adam_v;
  std::vector<float> xi_params, xi_adam_m, xi_adam_v;
};

}  // namespace gladius
