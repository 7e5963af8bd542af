#include "host/cli/run_checkpoint.hpp"

#include <optional>
#include <stdexcept>
#include <vector>

#include "gladius/checkpoint.hpp"
#include "host/cli/checkpoint_schedule.hpp"
#include "host/cli/divergence_check.hpp"

namespace gladius::cli {

namespace fs = std::filesystem;

std::string last_checkpoint_text(const fs::path& dir, const char* good) {
  const std::vector<fs::path> kept = list_checkpoints(dir);
  if (kept.empty()) return "no checkpoint was written";
  return std::string("the last ") + good + "checkpoint is " + kept.back().string();
}

fs::path write_checkpoint(const Trainer& trainer, const fs::path& dir, int keep) {
  const Checkpoint checkpoint = make_checkpoint(trainer);
  if (const std::optional<std::string> bad = non_finite_state(checkpoint.state)) {
    throw std::runtime_error("training diverged by iteration " +
                             std::to_string(trainer.iteration()) + ": " + *bad + "; " +
                             last_checkpoint_text(dir, "good ") + "; " +
                             std::string(divergence_hint(trainer.algo())));
  }
  const fs::path file = checkpoint_file(dir, trainer.iteration());
  save_checkpoint(file, checkpoint);
  prune_checkpoints(dir, keep);
  return file;
}

}  // namespace gladius::cli
