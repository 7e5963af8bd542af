// Acrobot-v1 as gymnasium/envs/classic_control/acrobot.py: the "book" dynamics (Sutton & Barto
// 2018), one RK4 step of dt = 0.2 s per action, angles wrapped to [-pi, pi], joint velocities
// clipped to the bounds below.
#pragma once

#include <array>
#include <numbers>

#include "gladius/envs.hpp"
#include "host/envs/env_rng.hpp"

namespace gladius::envs {

class Acrobot final : public Env {
 public:
  static constexpr double kDt = 0.2;
  static constexpr double kLinkLength1 = 1.0;
  static constexpr double kLinkMass1 = 1.0;
  static constexpr double kLinkMass2 = 1.0;
  static constexpr double kLinkComPos1 = 0.5;
  static constexpr double kLinkComPos2 = 0.5;
  static constexpr double kLinkMoi = 1.0;  // both links
  static constexpr double kGravity = 9.8;
  static constexpr double kMaxVel1 = 4 * std::numbers::pi;
  static constexpr double kMaxVel2 = 9 * std::numbers::pi;
  static constexpr std::array<double, 3> kAvailTorque = {-1.0, 0.0, +1.0};
  static constexpr double kResetBound = 0.1;  // each state entry ~ U(-0.1, 0.1), then float32
  static constexpr int kMaxEpisodeSteps = 500;
  static constexpr int kStateDim = 4;
  static constexpr int kObservationDim = 6;

  std::string id() const override { return "Acrobot-v1"; }
  int observation_dim() const override { return kObservationDim; }
  int num_actions() const override { return static_cast<int>(kAvailTorque.size()); }
  int max_episode_steps() const override { return kMaxEpisodeSteps; }
  std::vector<float> observation_low() const override;
  std::vector<float> observation_high() const override;
  std::vector<double> state() const override;

 protected:
  std::vector<float> reset_physics(std::optional<std::uint64_t> seed) override;
  StepResult step_physics(int action) override;
  void set_physics_state(std::span<const double> state) override;

 private:
  // theta1, theta2, dtheta1, dtheta2 and the torque, which Gymnasium carries as a fifth
  // state entry with zero derivative.
  using Augmented = std::array<double, kStateDim + 1>;
  static Augmented derivatives(const Augmented& s);
  std::vector<float> observation() const;

  std::array<double, kStateDim> state_{};
  EnvRng rng_{RngStream::kEnvironment};
};

}  // namespace gladius::envs
