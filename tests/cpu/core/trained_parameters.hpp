// What a test reads back from a trainer: the parameters of a named network, on the host, so
// two trainings can be compared bit for bit.
#pragma once

#include <vector>

#include "gladius/backend.hpp"
#include "gladius/trainer.hpp"
#include "host/core/trainer_support.hpp"

namespace gladius::test {

inline std::vector<float> replica_params(Backend& backend, const Trainer& trainer,
                                         const char* network, int replica) {
  const Network& n = trainer.network(network);
  return download(backend, n.replica_params(replica), n.stride());
}

// Every replica's parameters of the network, replica after replica.
inline std::vector<float> network_params(Backend& backend, const Trainer& trainer,
                                         const char* network) {
  const Network& n = trainer.network(network);
  return download(backend, n.params.data(), n.total());
}

}  // namespace gladius::test
