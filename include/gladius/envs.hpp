// Environments: C++ ports of Gymnasium 1.x CartPole-v1, Acrobot-v1 and LunarLander-v3.
//
// Each environment keeps Gymnasium's constants, integrator, float32 observation layout, reward,
// termination rule and reset distribution, and wears Gymnasium's TimeLimit (500 / 500 / 1000
// steps): `truncated` is set on the step that reaches the limit, separately from `terminated`,
// and both may be set on the same step. Randomness comes from a Philox stream keyed by the
// reset seed, so runs are reproducible; it is not numpy's stream, so a given seed starts
// elsewhere than in Gymnasium, from the same distribution.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace gladius {

struct StepResult {
  std::vector<float> observation;
  double reward = 0;
  bool terminated = false;  // the MDP reached a terminal state: do not bootstrap
  bool truncated = false;   // the time limit cut the episode: bootstrap from `observation`
};

// One environment. Not thread-safe; one instance per thread.
class Env {
 public:
  virtual ~Env() = default;

  // Starts an episode whose randomness is a pure function of `seed`.
  std::vector<float> reset(std::uint64_t seed);
  // Starts an episode continuing the random stream of the last seeded reset (seed 0 if none),
  // as Gymnasium's reset(seed=None) does.
  std::vector<float> reset();
  // Throws std::logic_error before reset() or after the episode ended (reset first), and
  // std::out_of_range for an action outside [0, num_actions()).
  StepResult step(int action);

  virtual std::string id() const = 0;
  virtual int observation_dim() const = 0;
  virtual int num_actions() const = 0;
  virtual int max_episode_steps() const = 0;
  // The bounds of Gymnasium's observation_space Box, per dimension, as the float32 values
  // Gymnasium holds (+-infinity where unbounded), so a dataset records the space Gymnasium has.
  virtual std::vector<float> observation_low() const = 0;
  virtual std::vector<float> observation_high() const = 0;

  // Physical state in Gymnasium's layout (env.unwrapped.state): CartPole (x, x_dot, theta,
  // theta_dot), Acrobot (theta1, theta2, dtheta1, dtheta2). set_state() is allowed during an
  // episode (after reset, before it ends) and leaves the time-limit count alone, as setting
  // env.unwrapped.state does. Environments without such a state (LunarLander) throw
  // std::logic_error.
  virtual std::vector<double> state() const;
  void set_state(std::span<const double> state);

  std::int64_t elapsed_steps() const { return elapsed_steps_; }
  bool episode_over() const { return episode_over_; }

 protected:
  // The unwrapped environment's reset and step (no time limit, no argument checks). reset
  // re-seeds the environment's random stream when given a seed, else continues it.
  virtual std::vector<float> reset_physics(std::optional<std::uint64_t> seed) = 0;
  virtual StepResult step_physics(int action) = 0;
  virtual void set_physics_state(std::span<const double> state);

 private:
  bool seeded_ = false;
  std::int64_t elapsed_steps_ = 0;
  bool has_reset_ = false;
  bool episode_over_ = false;
};

// Ids make_env() knows, in a fixed order.
std::vector<std::string> known_env_ids();

// "CartPole-v1", "Acrobot-v1" or "LunarLander-v3"; anything else throws std::invalid_argument
// listing the known ids.
std::unique_ptr<Env> make_env(std::string_view id);

// N copies of one environment stepped together, for batched evaluation.
//
// reset(seed) seeds copy i with seed + i (as Gymnasium's vector envs do). With auto-reset on, a
// copy whose episode ended is reset (continuing its random stream) inside the same step(): the
// step's observation row is then the new episode's first observation and the last
// observation of the finished episode is in final_observations(). With auto-reset off, a copy
// whose episode ended is frozen: later steps ignore its action and report reward 0, its
// latched flags and its last observation, until reset().
class VectorEnv {
 public:
  struct Batch {
    std::vector<float> observations;  // num_envs x observation_dim, row-major
    std::vector<double> rewards;
    std::vector<std::uint8_t> terminated;
    std::vector<std::uint8_t> truncated;
  };

  VectorEnv(std::string_view id, int num_envs, bool auto_reset);

  // Returns num_envs x observation_dim first observations.
  std::vector<float> reset(std::uint64_t seed);
  // `actions` has num_envs entries; throws std::invalid_argument otherwise.
  const Batch& step(std::span<const int> actions);

  int num_envs() const { return static_cast<int>(envs_.size()); }
  int observation_dim() const { return observation_dim_; }
  int num_actions() const { return num_actions_; }
  bool auto_reset() const { return auto_reset_; }
  const std::string& id() const { return id_; }
  // Copy i's episode ended and (auto-reset off) it is frozen.
  bool episode_over(int i) const;
  bool all_episodes_over() const;
  // Rows of copies whose episode ended in the last step (auto-reset on); other rows are stale.
  const std::vector<float>& final_observations() const { return final_observations_; }
  Env& env(int i) { return *envs_.at(i); }

 private:
  std::string id_;
  int observation_dim_ = 0;
  int num_actions_ = 0;
  bool auto_reset_ = false;
  std::vector<std::unique_ptr<Env>> envs_;
  Batch batch_;
  std::vector<float> final_observations_;
};

}  // namespace gladius
