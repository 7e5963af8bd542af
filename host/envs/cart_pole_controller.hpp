// CartPole-v1 controller: push the cart under where the pole is heading.
#pragma once

#include "gladius/policies.hpp"

namespace gladius::envs {

class CartPoleController final : public Policy {
 public:
  // Weight of the angular velocity against the angle: looking 0.5 s ahead damps the swing
  // enough to balance for the whole 500 steps (the plain theta + theta_dot rule falls early
  // on some seeds).
  static constexpr float kLookAhead = 0.5f;
  static constexpr int kPushLeft = 0, kPushRight = 1;

  int act(std::span<const float> obs) override {
    return obs[2] + kLookAhead * obs[3] > 0 ? kPushRight : kPushLeft;
  }
  std::string name() const override { return "heuristic"; }
};

}  // namespace gladius::envs
