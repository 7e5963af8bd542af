// Noticing a diverged run before it damages anything (DESIGN.md section 13): a non-finite
// logged quantity stops training, and a checkpoint is never written from non-finite networks,
// so the run folder keeps its last good checkpoint.
#pragma once

#include <optional>
#include <string>

#include "gladius/checkpoint.hpp"
#include "gladius/off_gladius_trainer.hpp"

namespace gladius::cli {

// "replica 2's descent_loss is nan" for the first non-finite quantity of a log interval, or
// nullopt. The Off-GLADIUS diagnostics (td_term, debias_term, max_abs_q) count only where the
// trainer fills them (`diagnostics`).
std::optional<std::string> non_finite_metric(const TrainingMetrics& metrics, bool diagnostics);

// "replica 0's q params value 17 is inf" for the first non-finite float of a checkpoint's
// networks or Adam moments, or nullopt.
std::optional<std::string> non_finite_state(const Checkpoint& checkpoint);

}  // namespace gladius::cli
