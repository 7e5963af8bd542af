// PPO settings: validation and the per-environment targets this project documents.
#include <cmath>
#include <stdexcept>
#include <string>

#include "gladius/envs.hpp"
#include "gladius/ppo.hpp"

namespace gladius {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("PPO: " + what);
}

}  // namespace

void PpoConfig::validate() const {
  make_env(env_id);  // throws naming the known ids
  require(std::isfinite(target_return), "target return must be finite");
  require(max_steps >= 1, "max steps must be >= 1, got " + std::to_string(max_steps));
  require(n_steps >= 2, "n_steps must be >= 2, got " + std::to_string(n_steps));
  require(batch >= 2 && batch <= n_steps,
          "minibatch must be in [2, n_steps], got " + std::to_string(batch));
  require(epochs >= 1, "epochs must be >= 1, got " + std::to_string(epochs));
  require(lr > 0 && std::isfinite(lr), "learning rate must be positive");
  require(adam_eps > 0, "Adam eps must be positive");
  require(gamma > 0 && gamma <= 1, "gamma must be in (0, 1]");
  require(gae_lambda >= 0 && gae_lambda <= 1, "GAE lambda must be in [0, 1]");
  require(clip > 0, "clip range must be positive");
  require(value_coef > 0, "value coefficient must be positive");
  require(max_grad_norm > 0, "max gradient norm must be positive");
  require(window >= 1, "episode window must be >= 1");
  for (int h : hidden) require(h >= 1 && h <= MlpSpec::kMaxWidth, "hidden width out of range");
}

// Targets: sub-optimal on purpose (the paper's behaviour policy is "sub-optimal PPO"), well
// below the solved thresholds 475 / -100 / 200 yet far above random (22.6 / -498.6 / -184).
double PpoConfig::default_target(std::string_view env_id) {
  if (env_id == "CartPole-v1") return 200.0;
  if (env_id == "Acrobot-v1") return -150.0;
  if (env_id == "LunarLander-v3") return 50.0;
  make_env(env_id);  // throws naming the known ids
  return 0.0;
}

// Step budgets: a few times what the GLADIUS authors trained for (100k, 100k, 150k), so the
// target stops the run well before the budget does.
std::int64_t PpoConfig::default_max_steps(std::string_view env_id) {
  if (env_id == "LunarLander-v3") return 1'000'000;
  return 300'000;
}

}  // namespace gladius
