#include "host/envs/cart_pole.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace gladius::envs {

// Gymnasium: high = [2 x_threshold, inf, 2 theta_threshold, inf] as float32, low = -high.
std::vector<float> CartPole::observation_high() const {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  return {static_cast<float>(kXThreshold * 2), kInf, static_cast<float>(kThetaThreshold * 2), kInf};
}

std::vector<float> CartPole::observation_low() const {
  std::vector<float> low = observation_high();
  for (float& v : low) v = -v;
  return low;
}

std::vector<double> CartPole::state() const {
  return {state_.begin(), state_.end()};
}

std::vector<float> CartPole::observation() const {
  return {static_cast<float>(state_[0]), static_cast<float>(state_[1]),
          static_cast<float>(state_[2]), static_cast<float>(state_[3])};
}

std::vector<float> CartPole::reset_physics(std::optional<std::uint64_t> seed) {
  if (seed) rng_.seed(*seed);
  for (double& s : state_) s = rng_.uniform(-kResetBound, kResetBound);
  return observation();
}

void CartPole::set_physics_state(std::span<const double> state) {
  if (state.size() != kStateDim) {
    throw std::invalid_argument("CartPole-v1: set_state() takes 4 values (x, x_dot, theta, " +
                                std::string("theta_dot), got ") + std::to_string(state.size()));
  }
  for (int i = 0; i < kStateDim; ++i) state_[i] = state[i];
}

StepResult CartPole::step_physics(int action) {
  const auto [x, x_dot, theta, theta_dot] = state_;
  const double force = action == 1 ? kForceMag : -kForceMag;
  const double costheta = std::cos(theta);
  const double sintheta = std::sin(theta);
  // Operation order follows Gymnasium's expression so float64 rounding matches step for step.
  const double temp = (force + kPoleMassLength * (theta_dot * theta_dot) * sintheta) / kTotalMass;
  const double thetaacc = (kGravity * sintheta - costheta * temp) /
                          (kLength * (4.0 / 3.0 - kMassPole * (costheta * costheta) / kTotalMass));
  const double xacc = temp - kPoleMassLength * thetaacc * costheta / kTotalMass;
  state_ = {x + kTau * x_dot, x_dot + kTau * xacc, theta + kTau * theta_dot,
            theta_dot + kTau * thetaacc};

  StepResult result;
  result.terminated = state_[0] < -kXThreshold || state_[0] > kXThreshold ||
                      state_[2] < -kThetaThreshold || state_[2] > kThetaThreshold;
  // +1 on every step, the terminating one included (Gymnasium's default reward).
  result.reward = 1.0;
  result.observation = observation();
  return result;
}

}  // namespace gladius::envs
