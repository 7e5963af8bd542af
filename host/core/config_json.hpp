// OffGladiusConfig <-> JSON, for checkpoint headers and run records.
#pragma once

#include <nlohmann/json.hpp>

#include "gladius/off_gladius_config.hpp"

namespace gladius {

nlohmann::json config_to_json(const OffGladiusConfig& config);
// Throws nlohmann::json::exception on missing or mistyped keys.
OffGladiusConfig config_from_json(const nlohmann::json& json);

}  // namespace gladius
