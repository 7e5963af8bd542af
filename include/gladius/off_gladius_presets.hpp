// Named Off-GLADIUS settings (docs/DESIGN.md section 12), applied on top of an environment's
// paper defaults:
//   paper    Appendix B.2 exactly: Algorithm 1 with no stabiliser (the default);
//   stable   the setting docs/REPRODUCTION.md measured to train reliably on every paper
//            environment and seed;
//   authors  the authors' public code's tuned setting, as far as gladius can express it.
#pragma once

#include <string>
#include <string_view>

#include "gladius/off_gladius_config.hpp"

namespace gladius {

enum class OffGladiusPreset { kPaper, kStable, kAuthors };

// "paper", "stable" or "authors"; throws std::invalid_argument listing them otherwise.
OffGladiusPreset parse_off_gladius_preset(std::string_view name);
std::string preset_name(OffGladiusPreset preset);

// Rewrites `config` (the paper's defaults for the run's environment `env_id`, or the library's)
// with the preset's settings; every replica gets the preset's per-replica values, keeping its
// seed. `stable` has per-environment parts: the behaviour filter on Acrobot-v1 and
// LunarLander-v3, and LunarLander-v3's step (docs/DESIGN.md section 12.4).
void apply_off_gladius_preset(OffGladiusPreset preset, OffGladiusConfig& config,
                              const std::string& env_id = "");

}  // namespace gladius
