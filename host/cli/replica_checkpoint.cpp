#include "host/cli/replica_checkpoint.hpp"

#include <stdexcept>

namespace gladius::cli {

ReplicaCheckpoint load_replica_checkpoint(const std::filesystem::path& file_or_dir, int replica) {
  ReplicaCheckpoint r{resolve_checkpoint(file_or_dir), {}};
  r.checkpoint = load_checkpoint(r.file);
  const int replicas = r.checkpoint.replicas();
  if (replica < 0 || replica >= replicas) {
    throw std::invalid_argument("--replica " + std::to_string(replica) +
                                " is out of range: " + r.file.string() + " holds replicas 0.." +
                                std::to_string(replicas - 1));
  }
  return r;
}

}  // namespace gladius::cli
