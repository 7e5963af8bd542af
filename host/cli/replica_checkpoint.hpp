// Loading one replica of a run for the commands that act with it (q, eval).
#pragma once

#include <filesystem>
#include <string>

#include "gladius/checkpoint.hpp"

namespace gladius::cli {

struct ReplicaCheckpoint {
  std::filesystem::path file;  // the checkpoint file read (a run folder's latest)
  Checkpoint checkpoint;
};

// resolve_checkpoint and load_checkpoint, then --replica checked against what the file holds:
// an out-of-range replica is std::invalid_argument naming the file and the valid range.
ReplicaCheckpoint load_replica_checkpoint(const std::filesystem::path& file_or_dir, int replica);

}  // namespace gladius::cli
