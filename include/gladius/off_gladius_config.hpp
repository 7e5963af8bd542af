// Off-GLADIUS hyper-parameters (paper Appendix B.2; defaults from docs/DESIGN.md section 1).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "gladius/trainer_config.hpp"

namespace gladius {

enum class StepSchedule {
  kConstant,     // Adam with constant lr_q / lr_xi
  kInverseTime,  // lr_t = c1 / (c2 + t), c1 = lr, c2 = schedule_c2
};

// Off-GLADIUS's settings: the shared ones (TrainerConfig) and Algorithm 1's own, the ascent
// steps per descent step and the step-size schedule (docs/DESIGN.md section 1.8).
struct OffGladiusConfig : TrainerConfig {
  int xi_steps = 5;
  StepSchedule schedule = StepSchedule::kConstant;
  float schedule_c2 = 1000.0f;
  // Iterations per window of the iterate average of replicas with average_q: the acting network
  // becomes the mean of Q after each of a window's iterations when the window ends.
  std::int64_t average_window = 1000;
  // Iterations at the start of the run whose descent step regresses Q(s, a) on the dataset's
  // discounted return-to-go instead of the soft Bellman target (docs/DESIGN.md section 12.7):
  // Q starts its Bellman descent from the behaviour's values, level and shape, rather than from
  // a constant. The xi steps run as usual, so xi follows Q. 0 (the paper): no warm start.
  std::int64_t mc_warm_start = 0;

  // Throws std::invalid_argument naming the field, its value and the accepted range.
  void validate() const;

  static constexpr int kMaxXiSteps = 1 << 16;

  // docs/DESIGN.md section 1 table: "CartPole-v1", "Acrobot-v1", "LunarLander-v3".
  static OffGladiusConfig paper_defaults(const std::string& env_id);
};

// Reads a TOML config: top-level keys gamma, batch, xi_steps, iterations, hidden (array, []
// for linear), init_gain, log_every, schedule ("constant" | "inverse_time"), schedule_c2,
// average_window, mc_warm_start,
// adam_beta1, adam_beta2, adam_eps, and either scalars seed, lr_q, lr_xi, lambda for one
// replica or [[replica]] tables with those keys. Unknown keys, values of the wrong type, integers
// that do not fit their field and nesting deeper than a config needs are errors naming the file
// and key (std::invalid_argument), as is a file that is not a regular, readable file.
OffGladiusConfig load_config_toml(const std::filesystem::path& file,
                                  OffGladiusConfig base = OffGladiusConfig{});

}  // namespace gladius
