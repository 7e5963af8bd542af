// LunarLander-v3 (discrete actions, no wind) as gymnasium/envs/box2d/lunar_lander.py, on Box2D.
//
// Gymnasium runs pybox2d (Box2D 2.3); this port runs the system's Box2D 2.4, whose solver
// differs in detail, so trajectories agree in distribution rather than step for step.
#pragma once

#include <box2d/box2d.h>

#include <array>
#include <memory>

#include "gladius/envs.hpp"
#include "host/envs/env_rng.hpp"

namespace gladius::envs {

// The environment is its own contact listener, as Gymnasium's ContactDetector only flips the
// environment's game-over and leg-contact flags.
class LunarLander final : public Env, private b2ContactListener {
 public:
  static constexpr double kFps = 50;
  static constexpr double kScale = 30.0;  // pixels per metre
  static constexpr double kMainEnginePower = 13.0;
  static constexpr double kSideEnginePower = 0.6;
  static constexpr double kInitialRandom = 1000.0;  // bound of the initial random force
  static constexpr std::array<std::array<double, 2>, 6> kLanderPoly = {
      {{-14, +17}, {-17, 0}, {-17, -10}, {+17, -10}, {+17, 0}, {+14, +17}}};
  static constexpr double kLegAway = 20;
  static constexpr double kLegDown = 18;
  static constexpr double kLegW = 2, kLegH = 8;
  static constexpr double kLegSpringTorque = 40;
  static constexpr double kSideEngineHeight = 14;
  // Gymnasium offsets the side-engine impulse by 17 px along the body's x axis (presumably a
  // typo for kSideEngineHeight, kept because it shapes the torque the side engines give).
  static constexpr double kSideEngineXOffset = 17;
  static constexpr double kSideEngineAway = 12;
  static constexpr double kMainEngineYLocation = 4;
  static constexpr double kViewportW = 600, kViewportH = 400;
  static constexpr double kGravity = -10.0;
  static constexpr int kChunks = 11;  // terrain segments
  static constexpr int kVelocityIterations = 6 * 30, kPositionIterations = 2 * 30;
  static constexpr int kMaxEpisodeSteps = 1000;
  static constexpr int kObservationDim = 8;

  enum Action { kNoop = 0, kFireLeft = 1, kFireMain = 2, kFireRight = 3 };

  LunarLander();
  ~LunarLander() override;

  std::string id() const override { return "LunarLander-v3"; }
  int observation_dim() const override { return kObservationDim; }
  int num_actions() const override { return 4; }
  int max_episode_steps() const override { return kMaxEpisodeSteps; }
  std::vector<float> observation_low() const override;
  std::vector<float> observation_high() const override;

 protected:
  std::vector<float> reset_physics(std::optional<std::uint64_t> seed) override;
  StepResult step_physics(int action) override;

 private:
  void BeginContact(b2Contact* contact) override;
  void EndContact(b2Contact* contact) override;
  void build_world();

  EnvRng rng_{RngStream::kEnvironment};
  std::unique_ptr<b2World> world_;
  b2Body* lander_ = nullptr;
  std::array<b2Body*, 2> legs_{};
  std::array<bool, 2> leg_contact_{};
  bool game_over_ = false;
  bool has_prev_shaping_ = false;
  double prev_shaping_ = 0;
  double helipad_y_ = 0;
};

}  // namespace gladius::envs
