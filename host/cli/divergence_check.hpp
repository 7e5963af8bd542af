// Noticing a diverged run before it damages anything (DESIGN.md section 13): a non-finite
// logged quantity stops training, and a checkpoint is never written from a state that is no
// longer finite, so the run folder keeps its last good checkpoint.
#pragma once

#include <optional>
#include <string>

#include "gladius/trainer_state.hpp"
#include "gladius/training_metrics.hpp"

namespace gladius::cli {

// "replica 2's descent_loss is nan" for the first non-finite quantity of a log interval, or
// nullopt. The Off-GLADIUS diagnostics (td_term, debias_term, max_abs_q) count only where the
// trainer fills them (`diagnostics`).
std::optional<std::string> non_finite_metric(const TrainingMetrics& metrics, bool diagnostics);

// "replica 0's xi Adam v value 17 is inf" for the first float of a trainer's state that
// load_checkpoint would refuse: in every named network's parameters and Adam moments (a second
// moment must also be non-negative) and in the metric sums not yet read; or nullopt.
std::optional<std::string> non_finite_state(const TrainerState& state);

}  // namespace gladius::cli
