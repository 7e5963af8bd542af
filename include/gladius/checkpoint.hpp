// Checkpoints: the trained networks of a run, versioned and checksummed.
//
// File layout (little-endian):
//   8 bytes  magic "GLADCKPT"
//   u32      format version (kCheckpointVersion)
//   u64      header length H, then H bytes of JSON: q and xi MlpSpec, the OffGladiusConfig, the
//            iteration, the replica count and the float count of each section; other
//            algorithms than Off-GLADIUS add "algo" and "algo_settings"
//   floats   per replica: q params, q Adam m, q Adam v, xi params, xi Adam m, xi Adam v
//            (each MlpLayout::stride() floats)
//   u64      FNV-1a 64 checksum of every preceding byte
// Written to "<file>.tmp" and renamed, so a reader never sees a partial checkpoint.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "gladius/mlp.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/off_gladius_trainer.hpp"

namespace gladius {

inline constexpr std::uint32_t kCheckpointVersion = 1;

struct Checkpoint {
  // Which trainer wrote it: "off-gladius" (also when the header has no "algo" key), "cql",
  // "optidice".
  // Whatever the algorithm, q_params are the network that `gladius q` and `gladius eval` read.
  std::string algo = "off-gladius";
  // The algorithm's own settings as a JSON object text ("" for off-gladius).
  std::string algo_settings;
  MlpSpec q_spec;
  MlpSpec xi_spec;
  OffGladiusConfig config;
  std::int64_t iteration = 0;
  std::vector<ReplicaState> replicas;
};

void save_checkpoint(const std::filesystem::path& file, const Checkpoint& checkpoint);
// Throws std::runtime_error naming the file and the defect (bad magic, unsupported version,
// truncated, checksum mismatch, inconsistent sizes).
Checkpoint load_checkpoint(const std::filesystem::path& file);
// A file is itself; a run folder means its latest checkpoint (highest iteration in
// checkpoint-<iteration>.gckpt). Throws when none is found.
std::filesystem::path resolve_checkpoint(const std::filesystem::path& file_or_dir);
// Checkpoint of the trainer's current state.
Checkpoint make_checkpoint(const OffGladiusTrainer& trainer);

}  // namespace gladius
