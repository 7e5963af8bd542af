#include "host/envs/acrobot.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace gladius::envs {
namespace {

constexpr double kPi = std::numbers::pi;

// Gymnasium's wrap(): shifts by whole turns, so it is exact for angles already in range.
double wrap(double x, double low, double high) {
  const double diff = high - low;
  while (x > high) x = x - diff;
  while (x < low) x = x + diff;
  return x;
}

}  // namespace

// Gymnasium: high = [1, 1, 1, 1, MAX_VEL_1, MAX_VEL_2] as float32, low = -high.
std::vector<float> Acrobot::observation_high() const {
  return {1.0f, 1.0f, 1.0f, 1.0f, static_cast<float>(kMaxVel1), static_cast<float>(kMaxVel2)};
}

std::vector<float> Acrobot::observation_low() const {
  std::vector<float> low = observation_high();
  for (float& v : low) v = -v;
  return low;
}

std::vector<double> Acrobot::state() const {
  return {state_.begin(), state_.end()};
}

std::vector<float> Acrobot::observation() const {
  return {static_cast<float>(std::cos(state_[0])), static_cast<float>(std::sin(state_[0])),
          static_cast<float>(std::cos(state_[1])), static_cast<float>(std::sin(state_[1])),
          static_cast<float>(state_[2]),           static_cast<float>(state_[3])};
}

std::vector<float> Acrobot::reset_physics(std::optional<std::uint64_t> seed) {
  if (seed) rng_.seed(*seed);
  // Gymnasium stores the reset state as float32 (then integrates in float64).
  for (double& s : state_) {
    s = static_cast<double>(static_cast<float>(rng_.uniform(-kResetBound, kResetBound)));
  }
  return observation();
}

void Acrobot::set_physics_state(std::span<const double> state) {
  if (state.size() != kStateDim) {
    throw std::invalid_argument("Acrobot-v1: set_state() takes 4 values (theta1, theta2, " +
                                std::string("dtheta1, dtheta2), got ") +
                                std::to_string(state.size()));
  }
  for (int i = 0; i < kStateDim; ++i) state_[i] = state[i];
}

// Gymnasium's _dsdt, book variant, with its operation order kept so float64 rounding matches.
Acrobot::Augmented Acrobot::derivatives(const Augmented& s) {
  constexpr double m1 = kLinkMass1, m2 = kLinkMass2, l1 = kLinkLength1;
  constexpr double lc1 = kLinkComPos1, lc2 = kLinkComPos2, I1 = kLinkMoi, I2 = kLinkMoi;
  constexpr double g = kGravity;
  const double theta1 = s[0], theta2 = s[1], dtheta1 = s[2], dtheta2 = s[3], a = s[4];
  const double d1 =
      m1 * (lc1 * lc1) + m2 * ((l1 * l1) + (lc2 * lc2) + 2 * l1 * lc2 * std::cos(theta2)) + I1 + I2;
  const double d2 = m2 * ((lc2 * lc2) + l1 * lc2 * std::cos(theta2)) + I2;
  const double phi2 = m2 * lc2 * g * std::cos(theta1 + theta2 - kPi / 2.0);
  const double phi1 = -m2 * l1 * lc2 * (dtheta2 * dtheta2) * std::sin(theta2) -
                      2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * std::sin(theta2) +
                      (m1 * lc1 + m2 * l1) * g * std::cos(theta1 - kPi / 2) + phi2;
  const double ddtheta2 =
      (a + d2 / d1 * phi1 - m2 * l1 * lc2 * (dtheta1 * dtheta1) * std::sin(theta2) - phi2) /
      (m2 * (lc2 * lc2) + I2 - (d2 * d2) / d1);
  const double ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
  return {dtheta1, dtheta2, ddtheta1, ddtheta2, 0.0};
}

StepResult Acrobot::step_physics(int action) {
  const Augmented y0 = {state_[0], state_[1], state_[2], state_[3], kAvailTorque[action]};
  // One classical RK4 step over [0, dt], as Gymnasium's rk4() with t = [0, dt].
  constexpr double dt = kDt, dt2 = kDt / 2.0;
  const auto axpy = [](const Augmented& y, double h, const Augmented& k) {
    Augmented out;
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = y[i] + h * k[i];
    return out;
  };
  const Augmented k1 = derivatives(y0);
  const Augmented k2 = derivatives(axpy(y0, dt2, k1));
  const Augmented k3 = derivatives(axpy(y0, dt2, k2));
  const Augmented k4 = derivatives(axpy(y0, dt, k3));
  std::array<double, kStateDim> next;
  for (int i = 0; i < kStateDim; ++i) {
    next[i] = y0[i] + dt / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  }
  next[0] = wrap(next[0], -kPi, kPi);
  next[1] = wrap(next[1], -kPi, kPi);
  next[2] = std::clamp(next[2], -kMaxVel1, kMaxVel1);
  next[3] = std::clamp(next[3], -kMaxVel2, kMaxVel2);
  state_ = next;

  StepResult result;
  // The tip is more than one link length above the pivot.
  result.terminated = -std::cos(state_[0]) - std::cos(state_[1] + state_[0]) > 1.0;
  result.reward = result.terminated ? 0.0 : -1.0;
  result.observation = observation();
  return result;
}

}  // namespace gladius::envs
