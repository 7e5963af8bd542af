// The Env base: Gymnasium's TimeLimit and OrderEnforcing wrappers around each environment.
#include <stdexcept>
#include <string>

#include "gladius/envs.hpp"

namespace gladius {

std::vector<float> Env::reset(std::uint64_t seed) {
  seeded_ = true;
  has_reset_ = true;
  elapsed_steps_ = 0;
  episode_over_ = false;
  return reset_physics(seed);
}

std::vector<float> Env::reset() {
  // Gymnasium draws a fresh seed from the OS here; gladius stays reproducible instead.
  if (!seeded_) return reset(0);
  has_reset_ = true;
  elapsed_steps_ = 0;
  episode_over_ = false;
  return reset_physics(std::nullopt);
}

StepResult Env::step(int action) {
  if (!has_reset_) throw std::logic_error(id() + ": step() called before reset()");
  if (episode_over_) {
    throw std::logic_error(id() + ": step() called after the episode ended (terminated or " +
                           "truncated at step " + std::to_string(elapsed_steps_) +
                           "); call reset() first");
  }
  if (action < 0 || action >= num_actions()) {
    throw std::out_of_range(id() + ": action " + std::to_string(action) + " is outside [0, " +
                            std::to_string(num_actions()) + ")");
  }
  StepResult result = step_physics(action);
  ++elapsed_steps_;
  // TimeLimit flags the step that reaches the limit, whether or not it also terminated.
  if (elapsed_steps_ >= max_episode_steps()) result.truncated = true;
  episode_over_ = result.terminated || result.truncated;
  return result;
}

std::vector<double> Env::state() const {
  throw std::logic_error(id() + " has no settable physical state (state() is for CartPole-v1 " +
                         "and Acrobot-v1)");
}

void Env::set_state(std::span<const double> state) {
  if (!has_reset_ || episode_over_) {
    throw std::logic_error(id() + ": set_state() needs a running episode; call reset() first");
  }
  set_physics_state(state);
}

void Env::set_physics_state(std::span<const double> /*state*/) {
  throw std::logic_error(id() + " has no settable physical state (set_state() is for " +
                         "CartPole-v1 and Acrobot-v1)");
}

}  // namespace gladius
