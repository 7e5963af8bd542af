// Configs <-> JSON, for checkpoint headers and run records. The shared settings have one set of
// keys; Off-GLADIUS's config adds xi_steps, schedule and schedule_c2 beside them.
#pragma once

#include <nlohmann/json.hpp>

#include "gladius/off_gladius_config.hpp"
#include "gladius/trainer_config.hpp"

namespace gladius {

nlohmann::json trainer_config_to_json(const TrainerConfig& config);
nlohmann::json config_to_json(const OffGladiusConfig& config);
// Throw std::invalid_argument naming the key on a missing or mistyped value and on one that
// does not fit its field (the ranges are validate()'s, left to the caller). Keys the config does
// not hold are ignored, so a baseline reads the shared part of a record that has more.
TrainerConfig trainer_config_from_json(const nlohmann::json& json);
OffGladiusConfig config_from_json(const nlohmann::json& json);

}  // namespace gladius
