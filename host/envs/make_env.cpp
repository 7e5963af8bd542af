// The registry of environment ids.
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>

#include "gladius/envs.hpp"
#include "host/envs/acrobot.hpp"
#include "host/envs/cart_pole.hpp"
#include "host/envs/lunar_lander.hpp"

namespace gladius {
namespace {

using Factory = std::function<std::unique_ptr<Env>()>;

const std::vector<std::pair<std::string, Factory>>& registry() {
  static const std::vector<std::pair<std::string, Factory>> entries = {
      {"CartPole-v1", [] { return std::make_unique<envs::CartPole>(); }},
      {"Acrobot-v1", [] { return std::make_unique<envs::Acrobot>(); }},
      {"LunarLander-v3", [] { return std::make_unique<envs::LunarLander>(); }},
  };
  return entries;
}

}  // namespace

std::vector<std::string> known_env_ids() {
  std::vector<std::string> ids;
  for (const auto& entry : registry()) ids.push_back(entry.first);
  return ids;
}

std::unique_ptr<Env> make_env(std::string_view id) {
  for (const auto& [name, factory] : registry()) {
    if (name == id) return factory();
  }
  std::string known;
  for (const auto& entry : registry()) known += (known.empty() ? "" : ", ") + entry.first;
  throw std::invalid_argument("unknown environment '" + std::string(id) + "'; known: " + known);
}

}  // namespace gladius
