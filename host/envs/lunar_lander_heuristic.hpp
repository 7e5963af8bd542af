// LunarLander-v3 controller: Gymnasium's heuristic() (gymnasium/envs/box2d/lunar_lander.py).
#pragma once

#include "gladius/policies.hpp"

namespace gladius::envs {

class LunarLanderHeuristic final : public Policy {
 public:
  static constexpr float kMaxAngle = 0.4f;         // more than 0.4 rad (22 degrees) is bad
  static constexpr float kHoverPerOffset = 0.55f;  // target height per unit of x offset
  static constexpr float kDeadband = 0.05f;        // do nothing below this much to do

  int act(std::span<const float> s) override;
  std::string name() const override { return "heuristic"; }
};

}  // namespace gladius::envs
