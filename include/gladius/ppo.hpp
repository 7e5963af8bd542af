// PPO (Schulman et al. 2017) on the CPU: the sub-optimal behaviour policy of the paper's data
// (docs/DESIGN.md "The paper's data").
//
// Hyper-parameters are stable-baselines3's PPO defaults (clipped surrogate with clip 0.2, GAE
// lambda 0.95, gamma 0.99, n_steps 2048 on one environment, minibatch 64, 10 epochs, Adam lr 3e-4
// with eps 1e-5, entropy coefficient 0, value coefficient 0.5, global gradient-norm clip 0.5,
// per-minibatch advantage normalisation, time-limit truncations bootstrapped from V), with
// separate policy and value networks of 64, 64 hidden units. SB3 uses tanh there; the library's
// MLP is ReLU, so these are ReLU networks (initialised as SB3 does: orthogonal, gain sqrt(2),
// policy output gain 0.01, value output gain 1).
//
// Policy file layout (little-endian), like gladius/checkpoint.hpp:
//   8 bytes  magic "GLADPPO\0"
//   u32      format version (kPpoPolicyVersion)
//   u64      header length H, then H bytes of JSON: env id, both MlpSpecs, the float count of
//            each section, and how training went (steps, episodes, last-20 mean return, ...)
//   floats   policy parameters, then value parameters (each MlpLayout::stride() floats)
//   u64      FNV-1a 64 checksum of every preceding byte
// Written to a temporary and renamed, so a reader never sees a partial file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "gladius/mlp.hpp"

namespace gladius {

inline constexpr std::uint32_t kPpoPolicyVersion = 1;

struct PpoConfig {
  std::string env_id;
  double target_return = 0;    // stop once the mean return of the last 20 episodes reaches it
  std::int64_t max_steps = 0;  // environment steps; stop here at the latest
  std::uint64_t seed = 0;
  int n_steps = 2048;
  int batch = 64;
  int epochs = 10;
  float lr = 3e-4f;
  float adam_eps = 1e-5f;
  double gamma = 0.99;
  double gae_lambda = 0.95;
  double clip = 0.2;
  double value_coef = 0.5;
  double max_grad_norm = 0.5;
  std::vector<int> hidden = {64, 64};
  int window = 20;  // episodes in the stopping rule's moving mean

  // Throws std::invalid_argument naming the field and its accepted range.
  void validate() const;
  // The target this project documents for `env_id` (CartPole-v1 200, Acrobot-v1 -150,
  // LunarLander-v3 50: reasonable, clearly below solved) and the default step budget.
  static double default_target(std::string_view env_id);
  static std::int64_t default_max_steps(std::string_view env_id);
};

// The trained networks and how training went.
struct PpoPolicyFile {
  std::string env_id;
  MlpSpec policy_spec;               // obs_dim -> hidden -> num_actions logits
  MlpSpec value_spec;                // obs_dim -> hidden -> 1
  std::vector<float> policy_params;  // MlpLayout(policy_spec).stride() floats
  std::vector<float> value_params;
  std::int64_t steps = 0;
  std::int64_t episodes = 0;
  double recent_mean_return = 0;  // mean of the last `window` training episodes
  double target_return = 0;
  bool reached_target = false;
  std::uint64_t seed = 0;
};

// Reported after every rollout of n_steps.
struct PpoProgress {
  std::int64_t steps = 0;
  std::int64_t episodes = 0;
  double recent_mean_return = 0;  // NaN before the first episode ends
  double seconds = 0;
};

// Trains until the target or max_steps; deterministic for a seed.
PpoPolicyFile train_ppo(const PpoConfig& config,
                        const std::function<void(const PpoProgress&)>& on_rollout = {});

void save_ppo_policy(const std::filesystem::path& file, const PpoPolicyFile& policy);
// Throws std::runtime_error naming the file and the defect (bad magic, unsupported version,
// truncated, checksum mismatch, inconsistent sizes).
PpoPolicyFile load_ppo_policy(const std::filesystem::path& file);

}  // namespace gladius
