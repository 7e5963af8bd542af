// Discrete CQL's settings (docs/DESIGN.md section 6.1).
#pragma once

#include <cstdint>
#include <string>

#include "gladius/trainer_config.hpp"

namespace gladius {

struct CqlConfig {
  // The shared settings, of which CQL reads the replicas' seed and lr_q (its one learning rate)
  // and keeps lambda only as the temperature of softmax evaluation; CQL's Adam runs at a
  // constant step.
  TrainerConfig common;
  float alpha = 1.0f;                       // weight of the conservative term
  std::int64_t target_update_every = 8000;  // hard target update period (d3rlpy's default)

  // Throws std::invalid_argument naming the field and the accepted range.
  void validate() const;

  // Defaults per environment: Off-GLADIUS's networks and iterations for "CartPole-v1",
  // "Acrobot-v1", "LunarLander-v3" with the CQL values of the Off-GLADIUS paper's baselines
  // (see cql_trainer.cpp); throws for any other environment.
  static CqlConfig paper_defaults(const std::string& env_id);
};

}  // namespace gladius
