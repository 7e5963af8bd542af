#include "gladius/trainer_state.hpp"

#include <stdexcept>

namespace gladius {

std::vector<float> NetworkState::replica_params(int replica) const {
  const std::size_t s = stride();
  const std::size_t begin = static_cast<std::size_t>(replica) * s;
  if (replica < 0 || begin + s > params.size()) {
    throw std::out_of_range("network " + name + " has no replica " + std::to_string(replica));
  }
  return std::vector<float>(params.begin() + static_cast<std::ptrdiff_t>(begin),
                            params.begin() + static_cast<std::ptrdiff_t>(begin + s));
}

const NetworkState* TrainerState::find_network(std::string_view name) const {
  for (const NetworkState& n : networks) {
    if (n.name == name) return &n;
  }
  return nullptr;
}

const NetworkState& TrainerState::network(std::string_view name) const {
  if (const NetworkState* n = find_network(name)) return *n;
  throw std::invalid_argument("the state has no network '" + std::string(name) + "' (it holds " +
                              (networks.empty() ? std::string("none") : network_names()) + ")");
}

std::string TrainerState::network_names() const {
  std::string out;
  for (const NetworkState& n : networks) out += (out.empty() ? "" : ", ") + n.name;
  return out;
}

}  // namespace gladius
