// The one training loop of `gladius train` and `gladius sweep` (docs/DESIGN.md section 2.3):
// train in chunks that end on every multiple of each given period (log, evaluation,
// checkpoint, ...) and at the end, handing each stop to the caller.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "gladius/trainer.hpp"

namespace gladius::cli {

// Trains `trainer` until it has completed `until` iterations. Each chunk ends at the next
// multiple of any period in `stop_every` (each at least 1) or at `until`; then `at_stop` runs
// with the chunk's length (trainer.iteration() says where it stopped). Nothing is read back
// here: reading the metrics, which waits for the backend, is the caller's choice at each stop.
void run_training_loop(Trainer& trainer, std::int64_t until,
                       const std::vector<std::int64_t>& stop_every,
                       const std::function<void(std::int64_t chunk)>& at_stop);

}  // namespace gladius::cli
