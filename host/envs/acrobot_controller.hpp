// Acrobot-v1 controller: energy pumping through the only actuated joint.
#pragma once

#include "gladius/policies.hpp"

namespace gladius::envs {

class AcrobotController final : public Policy {
 public:
  static constexpr int kTorqueNegative = 0, kTorquePositive = 2;
  static constexpr int kDtheta2 = 5;  // observation index of the second joint's velocity

  // The motor injects power torque * dtheta2, so pushing with dtheta2 always adds energy until
  // the tip swings above the bar. (Pushing with the first joint's velocity instead never swings
  // up in Gymnasium: -500 on seeds 0-19.)
  int act(std::span<const float> obs) override {
    return obs[kDtheta2] > 0 ? kTorquePositive : kTorqueNegative;
  }
  std::string name() const override { return "heuristic"; }
};

}  // namespace gladius::envs
