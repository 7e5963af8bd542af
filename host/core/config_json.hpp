// OffGladiusConfig <-> JSON, for checkpoint headers and run records.
#pragma once

#include <nlohmann/json.hpp>

#include "gladius/off_gladius_config.hpp"

namespace gladius {

nlohmann::json config_to_json(const OffGladiusConfig& config);
// Throws std::invalid_argument naming the key on a missing or mistyped value and on one that
// does not fit its field (the ranges are OffGladiusConfig::validate's, left to the caller).
OffGladiusConfig config_from_json(const nlohmann::json& json);

}  // namespace gladius
