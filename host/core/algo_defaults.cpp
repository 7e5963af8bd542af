#include "host/core/algo_defaults.hpp"

#include <stdexcept>

#include "gladius/cql_trainer.hpp"
#include "gladius/optidice_trainer.hpp"

namespace gladius {

bool is_paper_env(const std::string& env_id) {
  return env_id == "CartPole-v1" || env_id == "Acrobot-v1" || env_id == "LunarLander-v3";
}

OffGladiusConfig algo_common_defaults(const std::string& algo, const std::string& env_id) {
  if (algo != "off-gladius" && algo != "cql" && algo != "optidice") {
    throw std::invalid_argument("unknown algo '" + algo +
                                "' (expected off-gladius, cql or optidice)");
  }
  if (!is_paper_env(env_id)) return OffGladiusConfig{};
  if (algo == "cql") return CqlConfig::paper_defaults(env_id).common;
  if (algo == "optidice") return OptiDiceConfig::paper_defaults(env_id).common;
  return OffGladiusConfig::paper_defaults(env_id);
}

}  // namespace gladius
