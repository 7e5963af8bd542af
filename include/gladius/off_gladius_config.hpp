// Off-GLADIUS hyper-parameters (paper Appendix B.2; defaults from docs/DESIGN.md section 1).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "gladius/adam.hpp"
#include "gladius/soft_bellman.hpp"

namespace gladius {

enum class StepSchedule {
  kConstant,     // Adam with constant lr_q / lr_xi
  kInverseTime,  // lr_t = c1 / (c2 + t), c1 = lr, c2 = schedule_c2
};

// What one replica (one independent run) owns. Besides the seed and Algorithm 1's step sizes and
// temperature, the stabilisers (docs/DESIGN.md section 12), all off by default (the paper):
//   debias_weight, huber, abs_residual: the descent loss's DescentShape (gladius/soft_bellman.hpp);
//   grad_clip, weight_decay: the Adam step's (gladius/adam.hpp), for both networks;
//   lr_decay k: lr_t = lr / (1 + k t) for both networks, t the iterations completed before the
//               update (the authors' public code's decay; needs schedule = constant);
//   init_bias, init_bias_from_data: the output biases of Q and xi start at init_bias, or at the
//               dataset's mean reward / (1 - gamma), the value of earning the average reward
//               forever (instead of 0).
// Per replica, so that a grid over them trains in one launch.
struct ReplicaConfig {
  std::uint64_t seed = 0;
  float lr_q = 3e-4f;
  float lr_xi = 3e-3f;
  float lambda = 1.0f;
  float debias_weight = 1.0f;
  float huber = 0.0f;
  bool abs_residual = false;
  float grad_clip = 0.0f;
  float weight_decay = 0.0f;
  float lr_decay = 0.0f;
  float init_bias = 0.0f;
  bool init_bias_from_data = false;
  bool operator==(const ReplicaConfig&) const = default;

  DescentShape descent_shape() const {
    return DescentShape{debias_weight, huber, abs_residual ? 1 : 0, 0};
  }
};

struct OffGladiusConfig {
  float gamma = 0.99f;
  int batch = 1024;
  int xi_steps = 5;
  std::int64_t iterations = 20000;
  std::vector<int> hidden = {128, 128};
  float init_gain = 1.41421356f;  // orthogonal init gain sqrt(2)
  AdamConfig adam;
  StepSchedule schedule = StepSchedule::kConstant;
  float schedule_c2 = 1000.0f;
  std::int64_t log_every = 1000;
  // One entry per replica; the defaults are one run with seed 0.
  std::vector<ReplicaConfig> replicas = {ReplicaConfig{}};

  // Throws std::invalid_argument naming the field, its value and the accepted range.
  void validate() const;

  // Upper bounds validate() enforces: beyond them the rows one iteration samples no longer fit
  // the int row counts of the backends, and no run of that length would ever finish.
  static constexpr int kMaxBatch = 1 << 24;
  static constexpr int kMaxXiSteps = 1 << 16;
  static constexpr std::int64_t kMaxRowsPerIteration = std::int64_t{1} << 30;
  static constexpr std::int64_t kMaxIterations = std::int64_t{1} << 40;

  // docs/DESIGN.md section 1 table: "CartPole-v1", "Acrobot-v1", "LunarLander-v3".
  static OffGladiusConfig paper_defaults(const std::string& env_id);
};

// Reads a TOML config: top-level keys gamma, batch, xi_steps, iterations, hidden (array, []
// for linear), init_gain, log_every, schedule ("constant" | "inverse_time"), schedule_c2,
// adam_beta1, adam_beta2, adam_eps, and either scalars seed, lr_q, lr_xi, lambda for one
// replica or [[replica]] tables with those keys. Unknown keys, values of the wrong type, integers
// that do not fit their field and nesting deeper than a config needs are errors naming the file
// and key (std::invalid_argument), as is a file that is not a regular, readable file.
OffGladiusConfig load_config_toml(const std::filesystem::path& file,
                                  OffGladiusConfig base = OffGladiusConfig{});

}  // namespace gladius
