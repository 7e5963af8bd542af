// Writing a run's checkpoints (DESIGN.md section 13): never from a trainer whose state is no
// longer finite, and keeping only the latest --keep-checkpoints.
#pragma once

#include <filesystem>
#include <string>

#include "gladius/trainer.hpp"

namespace gladius::cli {

// "the last good checkpoint is DIR/checkpoint-N.gckpt" (or that there is none), for messages
// of a run that stops.
std::string last_checkpoint_text(const std::filesystem::path& dir, const char* good);

// Writes the trainer's checkpoint at its iteration (make_checkpoint, save_checkpoint) and keeps
// the latest `keep` (0: all). A parameter, Adam moment or metric sum that is no longer finite
// means the run diverged: nothing is written, so the folder keeps its last good checkpoint, and
// the error names the quantity, that checkpoint and the algorithm's divergence hint.
std::filesystem::path write_checkpoint(const Trainer& trainer, const std::filesystem::path& dir,
                                       int keep);

}  // namespace gladius::cli
