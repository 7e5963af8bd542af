// CartPole-v1 as gymnasium/envs/classic_control/cartpole.py (Barto, Sutton & Anderson 1983).
#pragma once

#include <array>
#include <numbers>

#include "gladius/envs.hpp"
#include "host/envs/env_rng.hpp"

namespace gladius::envs {

class CartPole final : public Env {
 public:
  static constexpr double kGravity = 9.8;
  static constexpr double kMassCart = 1.0;
  static constexpr double kMassPole = 0.1;
  static constexpr double kTotalMass = kMassPole + kMassCart;
  static constexpr double kLength = 0.5;  // half the pole's length
  static constexpr double kPoleMassLength = kMassPole * kLength;
  static constexpr double kForceMag = 10.0;
  static constexpr double kTau = 0.02;  // seconds per step, explicit Euler
  static constexpr double kThetaThreshold = 12 * 2 * std::numbers::pi / 360;
  static constexpr double kXThreshold = 2.4;
  static constexpr double kResetBound = 0.05;  // each state entry ~ U(-0.05, 0.05)
  static constexpr int kMaxEpisodeSteps = 500;
  static constexpr int kStateDim = 4;

  std::string id() const override { return "CartPole-v1"; }
  int observation_dim() const override { return kStateDim; }
  int num_actions() const override { return 2; }
  int max_episode_steps() const override { return kMaxEpisodeSteps; }
  std::vector<float> observation_low() const override;
  std::vector<float> observation_high() const override;
  std::vector<double> state() const override;

 protected:
  std::vector<float> reset_physics(std::optional<std::uint64_t> seed) override;
  StepResult step_physics(int action) override;
  void set_physics_state(std::span<const double> state) override;

 private:
  std::vector<float> observation() const;

  std::array<double, kStateDim> state_{};  // x, x_dot, theta, theta_dot
  EnvRng rng_{RngStream::kEnvironment};
};

}  // namespace gladius::envs
