// OptiDICE's settings (docs/DESIGN.md section 6.2).
#pragma once

#include <string>

#include "gladius/trainer_config.hpp"

namespace gladius {

struct OptiDiceConfig {
  // The shared settings, of which OptiDICE reads the replicas' seed, lr_q (the nu and policy
  // learning rate) and lr_xi (the w network's); lambda stays 1, so softmax evaluation runs the
  // policy itself.
  TrainerConfig common;
  float alpha = 1.0f;  // weight of the f-divergence regulariser

  // Throws std::invalid_argument naming the field and the accepted range.
  void validate() const;

  // The Off-GLADIUS paper's OptiDICE values for "CartPole-v1", "Acrobot-v1",
  // "LunarLander-v3": batch 1024, alpha 1, lr_v 3e-4, lr_w 3e-3 on LunarLander and 3e-4 on the
  // others; networks and iterations as Off-GLADIUS. Throws for any other environment.
  static OptiDiceConfig paper_defaults(const std::string& env_id);
};

}  // namespace gladius
