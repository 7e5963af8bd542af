#include "host/envs/lunar_lander.hpp"

#include <cmath>
#include <numbers>
#include <vector>

namespace gladius::envs {
namespace {

constexpr double kW = LunarLander::kViewportW / LunarLander::kScale;
constexpr double kH = LunarLander::kViewportH / LunarLander::kScale;
// Collision categories: the lander and its legs collide with the ground only.
constexpr std::uint16_t kGroundCategory = 0x0001;
constexpr std::uint16_t kLanderCategory = 0x0010;
constexpr std::uint16_t kLegCategory = 0x0020;

b2Vec2 vec(double x, double y) {
  return b2Vec2(static_cast<float>(x), static_cast<float>(y));
}

}  // namespace

LunarLander::LunarLander() = default;

// The world (and with it every body) goes before the listener it points at.
LunarLander::~LunarLander() {
  world_.reset();
}

// Gymnasium's bounds: positions within 2.5, velocities within 10 (5x the rated speed), the
// angle within 2 pi, the leg contacts in [0, 1] (their low is -0.0, as Gymnasium writes it).
std::vector<float> LunarLander::observation_low() const {
  return {-2.5f,  -2.5f, -10.0f, -10.0f, static_cast<float>(-2 * std::numbers::pi),
          -10.0f, -0.0f, -0.0f};
}

std::vector<float> LunarLander::observation_high() const {
  return {2.5f, 2.5f, 10.0f, 10.0f, static_cast<float>(2 * std::numbers::pi), 10.0f, 1.0f, 1.0f};
}

void LunarLander::BeginContact(b2Contact* contact) {
  const b2Body* a = contact->GetFixtureA()->GetBody();
  const b2Body* b = contact->GetFixtureB()->GetBody();
  if (a == lander_ || b == lander_) game_over_ = true;
  for (int i = 0; i < 2; ++i) {
    if (a == legs_[i] || b == legs_[i]) leg_contact_[i] = true;
  }
}

void LunarLander::EndContact(b2Contact* contact) {
  const b2Body* a = contact->GetFixtureA()->GetBody();
  const b2Body* b = contact->GetFixtureB()->GetBody();
  for (int i = 0; i < 2; ++i) {
    if (a == legs_[i] || b == legs_[i]) leg_contact_[i] = false;
  }
}

void LunarLander::build_world() {
  // A fresh world per episode, as Gymnasium does (its workaround for Gymnasium issue 728).
  world_ = std::make_unique<b2World>(vec(0, kGravity));
  world_->SetContactListener(this);
  game_over_ = false;
  has_prev_shaping_ = false;
  leg_contact_ = {false, false};

  // Terrain: random chunk heights, flattened around the helipad, then smoothed.
  std::array<double, kChunks + 1> height{};
  for (double& h : height) h = rng_.uniform(0, kH / 2);
  std::array<double, kChunks> chunk_x{};
  for (int i = 0; i < kChunks; ++i) chunk_x[i] = kW / (kChunks - 1) * i;
  helipad_y_ = kH / 4;
  for (int i = kChunks / 2 - 2; i <= kChunks / 2 + 2; ++i) height[i] = helipad_y_;
  std::array<double, kChunks> smooth_y{};
  for (int i = 0; i < kChunks; ++i) {
    // i - 1 = -1 reads the last height, as Python's negative index does.
    const double before = height[(i + kChunks) % (kChunks + 1)];
    smooth_y[i] = 0.33 * (before + height[i + 0] + height[i + 1]);
  }

  b2BodyDef moon_def;
  b2Body* moon = world_->CreateBody(&moon_def);
  b2EdgeShape floor;
  floor.SetTwoSided(vec(0, 0), vec(kW, 0));
  b2FixtureDef floor_def;  // pybox2d's default fixture: friction 0.2, density 0
  floor_def.shape = &floor;
  moon->CreateFixture(&floor_def);
  for (int i = 0; i < kChunks - 1; ++i) {
    b2EdgeShape edge;
    edge.SetTwoSided(vec(chunk_x[i], smooth_y[i]), vec(chunk_x[i + 1], smooth_y[i + 1]));
    b2FixtureDef edge_def;
    edge_def.shape = &edge;
    edge_def.density = 0;
    edge_def.friction = 0.1f;
    moon->CreateFixture(&edge_def);
  }

  const double initial_x = kViewportW / kScale / 2;
  const double initial_y = kViewportH / kScale;
  b2BodyDef lander_def;
  lander_def.type = b2_dynamicBody;
  lander_def.position = vec(initial_x, initial_y);
  lander_def.angle = 0.0f;
  lander_ = world_->CreateBody(&lander_def);
  std::array<b2Vec2, kLanderPoly.size()> hull;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    hull[i] = vec(kLanderPoly[i][0] / kScale, kLanderPoly[i][1] / kScale);
  }
  b2PolygonShape lander_shape;
  lander_shape.Set(hull.data(), static_cast<int32>(hull.size()));
  b2FixtureDef lander_fixture;
  lander_fixture.shape = &lander_shape;
  lander_fixture.density = 5.0f;
  lander_fixture.friction = 0.1f;
  lander_fixture.filter.categoryBits = kLanderCategory;
  lander_fixture.filter.maskBits = kGroundCategory;
  lander_fixture.restitution = 0.0f;
  lander_->CreateFixture(&lander_fixture);

  const double fx = rng_.uniform(-kInitialRandom, kInitialRandom);
  const double fy = rng_.uniform(-kInitialRandom, kInitialRandom);
  lander_->ApplyForceToCenter(vec(fx, fy), true);

  for (int k = 0; k < 2; ++k) {
    const double i = k == 0 ? -1.0 : +1.0;
    b2BodyDef leg_def;
    leg_def.type = b2_dynamicBody;
    leg_def.position = vec(initial_x - i * kLegAway / kScale, initial_y);
    leg_def.angle = static_cast<float>(i * 0.05);
    b2Body* leg = world_->CreateBody(&leg_def);
    b2PolygonShape leg_shape;
    leg_shape.SetAsBox(static_cast<float>(kLegW / kScale), static_cast<float>(kLegH / kScale));
    b2FixtureDef leg_fixture;
    leg_fixture.shape = &leg_shape;
    leg_fixture.density = 1.0f;
    leg_fixture.restitution = 0.0f;
    leg_fixture.filter.categoryBits = kLegCategory;
    leg_fixture.filter.maskBits = kGroundCategory;
    leg->CreateFixture(&leg_fixture);

    b2RevoluteJointDef joint;
    joint.bodyA = lander_;
    joint.bodyB = leg;
    joint.localAnchorA = vec(0, 0);
    joint.localAnchorB = vec(i * kLegAway / kScale, kLegDown / kScale);
    joint.enableMotor = true;
    joint.enableLimit = true;
    joint.maxMotorTorque = static_cast<float>(kLegSpringTorque);
    joint.motorSpeed = static_cast<float>(+0.3 * i);  // low enough not to jump back up
    // Gymnasium's leg travel: 0.5 rad of freedom, mirrored between the legs.
    if (k == 0) {
      joint.lowerAngle = static_cast<float>(+0.9 - 0.5);
      joint.upperAngle = +0.9f;
    } else {
      joint.lowerAngle = -0.9f;
      joint.upperAngle = static_cast<float>(-0.9 + 0.5);
    }
    world_->CreateJoint(&joint);
    legs_[k] = leg;
  }
}

std::vector<float> LunarLander::reset_physics(std::optional<std::uint64_t> seed) {
  if (seed) rng_.seed(*seed);
  build_world();
  // Gymnasium's reset returns the observation of one no-op step (not counted by TimeLimit).
  return step_physics(kNoop).observation;
}

StepResult LunarLander::step_physics(int action) {
  const double angle = lander_->GetAngle();
  const double tip[2] = {std::sin(angle), std::cos(angle)};
  const double side[2] = {-tip[1], tip[0]};
  // Engine dispersion is drawn every step, fired or not, as in Gymnasium.
  double dispersion[2];
  for (double& d : dispersion) d = rng_.uniform(-1.0, +1.0) / kScale;

  double m_power = 0.0;
  if (action == kFireMain) {
    m_power = 1.0;
    // 4 px below the centre, +-2 px of dispersion.
    const double ox =
        tip[0] * (kMainEngineYLocation / kScale + 2 * dispersion[0]) + side[0] * dispersion[1];
    const double oy =
        -tip[1] * (kMainEngineYLocation / kScale + 2 * dispersion[0]) - side[1] * dispersion[1];
    const b2Vec2 pos = lander_->GetPosition();
    const b2Vec2 impulse_pos = vec(pos.x + ox, pos.y + oy);
    lander_->ApplyLinearImpulse(
        vec(-ox * kMainEnginePower * m_power, -oy * kMainEnginePower * m_power), impulse_pos, true);
  }

  double s_power = 0.0;
  if (action == kFireLeft || action == kFireRight) {
    const double direction = action - 2;  // left engine -1, right engine +1
    s_power = 1.0;
    const double ox = tip[0] * dispersion[0] +
                      side[0] * (3 * dispersion[1] + direction * kSideEngineAway / kScale);
    const double oy = -tip[1] * dispersion[0] -
                      side[1] * (3 * dispersion[1] + direction * kSideEngineAway / kScale);
    const b2Vec2 pos = lander_->GetPosition();
    const b2Vec2 impulse_pos = vec(pos.x + ox - tip[0] * kSideEngineXOffset / kScale,
                                   pos.y + oy + tip[1] * kSideEngineHeight / kScale);
    lander_->ApplyLinearImpulse(
        vec(-ox * kSideEnginePower * s_power, -oy * kSideEnginePower * s_power), impulse_pos, true);
  }

  world_->Step(static_cast<float>(1.0 / kFps), kVelocityIterations, kPositionIterations);

  const b2Vec2 pos = lander_->GetPosition();
  const b2Vec2 vel = lander_->GetLinearVelocity();
  const double state[kObservationDim] = {
      (pos.x - kViewportW / kScale / 2) / (kViewportW / kScale / 2),
      (pos.y - (helipad_y_ + kLegDown / kScale)) / (kViewportH / kScale / 2),
      vel.x * (kViewportW / kScale / 2) / kFps,
      vel.y * (kViewportH / kScale / 2) / kFps,
      lander_->GetAngle(),
      20.0 * lander_->GetAngularVelocity() / kFps,
      leg_contact_[0] ? 1.0 : 0.0,
      leg_contact_[1] ? 1.0 : 0.0,
  };

  StepResult result;
  // Potential-based shaping: closer, slower, more level and legs down is better; ten points
  // per leg in contact, so lifting a leg after landing costs them back.
  const double shaping = -100 * std::sqrt(state[0] * state[0] + state[1] * state[1]) -
                         100 * std::sqrt(state[2] * state[2] + state[3] * state[3]) -
                         100 * std::abs(state[4]) + 10 * state[6] + 10 * state[7];
  double reward = has_prev_shaping_ ? shaping - prev_shaping_ : 0.0;
  prev_shaping_ = shaping;
  has_prev_shaping_ = true;
  reward -= m_power * 0.30;  // fuel: about -30 for a heuristic landing
  reward -= s_power * 0.03;

  if (game_over_ || std::abs(state[0]) >= 1.0) {  // body touched ground, or flew off screen
    result.terminated = true;
    reward = -100;
  }
  if (!lander_->IsAwake()) {  // came to rest: Box2D put it to sleep
    result.terminated = true;
    reward = +100;
  }
  result.reward = reward;
  result.observation.resize(kObservationDim);
  for (int i = 0; i < kObservationDim; ++i) result.observation[i] = static_cast<float>(state[i]);
  return result;
}

}  // namespace gladius::envs
