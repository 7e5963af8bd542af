// The registry's JSON side (gladius/trainer.hpp): how each algorithm's config is written into a
// checkpoint header or a run record and read back.
#pragma once

#include <nlohmann/json.hpp>

#include "gladius/trainer.hpp"

namespace gladius {

// The algorithm's config as a record holds it: `config` the settings (the shared keys, and
// Off-GLADIUS's own beside them), `settings` a baseline's own (an empty object for
// Off-GLADIUS).
struct AlgoConfigJson {
  nlohmann::json config;
  nlohmann::json settings = nlohmann::json::object();
};
AlgoConfigJson algo_config_to_json(const AlgoConfig& config);
// The reverse; `settings` may be null where the record has none. Throws std::invalid_argument
// naming a missing or mistyped key; validates nothing (the caller does, naming its file).
AlgoConfig algo_config_from_json(Algo algo, const nlohmann::json& config,
                                 const nlohmann::json* settings);

}  // namespace gladius
