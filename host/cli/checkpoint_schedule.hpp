// When `gladius train` writes a checkpoint during a run, and how many it keeps (DESIGN.md
// section 13). The training loop ends a chunk at every multiple of the checkpoint period, so
// checkpoints fall on the period's multiples, between log points too: a checkpoint holds the
// metric sums not read yet, so a resumed run continues bit for bit from any of them.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

namespace gladius::cli {

struct CheckpointPolicy {
  std::int64_t every = 0;    // iterations between checkpoints
  double max_seconds = 600;  // wall time after which the next chunk end writes one anyway
  int keep = 3;              // checkpoints kept, the latest; 0 keeps all
};

// The default --checkpoint-every: a tenth of the run, rounded up to a whole number of log
// intervals, so that by default every checkpoint falls on a metrics row.
std::int64_t default_checkpoint_every(std::int64_t iterations, std::int64_t log_every);

class CheckpointSchedule {
 public:
  explicit CheckpointSchedule(const CheckpointPolicy& policy) : policy_(policy) {}
  // Whether the chunk that ran from `previous` to `iteration` ends with a checkpoint: it reached
  // a multiple of `every`, or `seconds_since_last` (since the last checkpoint or the start)
  // reached max_seconds.
  bool due(std::int64_t previous, std::int64_t iteration, double seconds_since_last) const;

 private:
  CheckpointPolicy policy_;
};

// DIR/checkpoint-<iteration>.gckpt, the name `resolve_checkpoint` looks for.
std::filesystem::path checkpoint_file(const std::filesystem::path& dir, std::int64_t iteration);

// The checkpoint-<iteration>.gckpt files of `dir`, by iteration, lowest first.
std::vector<std::filesystem::path> list_checkpoints(const std::filesystem::path& dir);

// Removes all but the `keep` latest checkpoints of `dir` (none when keep is 0). Throws naming
// the file when one cannot be removed.
void prune_checkpoints(const std::filesystem::path& dir, int keep);

}  // namespace gladius::cli
