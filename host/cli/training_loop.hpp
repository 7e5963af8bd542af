// The one training loop of `gladius train` and `gladius sweep` (docs/DESIGN.md section 2.3):
// train in chunks that end on every multiple of each given period (log, evaluation, ...) and at
// the end, reading the metrics after each chunk.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "gladius/trainer.hpp"

namespace gladius::cli {

// Trains `trainer` until it has completed `until` iterations. Each chunk ends at the next
// multiple of any period in `stop_every` (each at least 1) or at `until`; after it the metrics
// are read (which waits for the backend) and passed to `at_stop` with the chunk's length.
void run_training_loop(Trainer& trainer, std::int64_t until,
                       const std::vector<std::int64_t>& stop_every,
                       const std::function<void(const TrainingMetrics&, std::int64_t)>& at_stop);

}  // namespace gladius::cli
