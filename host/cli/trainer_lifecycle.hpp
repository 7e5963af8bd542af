// What the run's life needs of a trainer (DESIGN.md section 13), in one place: writing its
// checkpoint (never from non-finite networks, keeping the latest K) and restoring it on
// --resume. Templates over the trainer type, like the rest of the CLI's drivers (section 2.3);
// the calls into the library are make_checkpoint(trainer), save_checkpoint, and the trainer's
// restore(replica, state), set_iteration(iteration), replicas() and iteration().
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/checkpoint.hpp"
#include "host/cli/checkpoint_schedule.hpp"
#include "host/cli/divergence_check.hpp"

namespace gladius::cli {

// A trainer resumes through restore() and set_iteration(); one without them cannot.
template <class Trainer>
constexpr bool kTrainerResumes = requires(Trainer& t, const ReplicaState& s) {
  t.restore(0, s);
  t.set_iteration(std::int64_t{0});
};

// Puts every replica of `checkpoint` into `trainer` and continues at its iteration: the
// sampler's and Adam's device counters follow from it (DESIGN.md section 2.6).
template <class Trainer>
void restore_trainer(Trainer& trainer, const Checkpoint& checkpoint, const std::string& algo) {
  if constexpr (kTrainerResumes<Trainer>) {
    if (checkpoint.replicas.size() != static_cast<std::size_t>(trainer.replicas())) {
      throw std::runtime_error("--resume: the checkpoint holds " +
                               std::to_string(checkpoint.replicas.size()) + " replicas, the run " +
                               std::to_string(trainer.replicas()));
    }
    for (int r = 0; r < trainer.replicas(); ++r) {
      trainer.restore(r, checkpoint.replicas[static_cast<std::size_t>(r)]);
    }
    trainer.set_iteration(checkpoint.iteration);
  } else {
    throw std::runtime_error("--resume: " + algo + " runs cannot be resumed yet");
  }
}

// "the last good checkpoint is DIR/checkpoint-N.gckpt" (or that there is none), for messages
// of a run that stops.
inline std::string last_checkpoint_text(const std::filesystem::path& dir, const char* good) {
  const std::vector<std::filesystem::path> kept = list_checkpoints(dir);
  if (kept.empty()) return "no checkpoint was written";
  return std::string("the last ") + good + "checkpoint is " + kept.back().string();
}

// Writes the trainer's checkpoint at its iteration and keeps the latest `keep` (0: all). A
// network or Adam moment that is no longer finite means the run diverged: nothing is written,
// so the folder keeps its last good checkpoint, and the error names the quantity and `hint`.
template <class Trainer>
std::filesystem::path write_checkpoint(const Trainer& trainer, const std::filesystem::path& dir,
                                       int keep, const std::string& hint) {
  const Checkpoint checkpoint = make_checkpoint(trainer);
  if (const std::optional<std::string> bad = non_finite_state(checkpoint)) {
    throw std::runtime_error("training diverged by iteration " +
                             std::to_string(trainer.iteration()) + ": " + *bad + "; " +
                             last_checkpoint_text(dir, "good ") + "; " + hint);
  }
  const std::filesystem::path file = checkpoint_file(dir, trainer.iteration());
  save_checkpoint(file, checkpoint);
  prune_checkpoints(dir, keep);
  return file;
}

}  // namespace gladius::cli
