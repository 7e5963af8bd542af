// Checkpoints: a trainer's complete state, versioned and checksummed (docs/DESIGN.md section 7).
//
// File layout (little-endian), format version 2:
//   8 bytes  magic "GLADCKPT"
//   u32      format version (kCheckpointVersion)
//   u64      header length H, then H bytes of JSON: format, algo, config (the shared settings,
//            and Off-GLADIUS's own beside them), algo_settings (a baseline's own), iteration,
//            replicas, networks (their names in order, the acting network first), for each
//            network N: N_spec, N_stride and, when Adam trains it, N_adam_step; metric_slots
//   floats   per replica: for each network its params, then (when Adam trains it) Adam m and
//            Adam v (each MlpLayout::stride() floats, padding included); then the replica's
//            metric_slots metric sums
//   u64      FNV-1a 64 checksum of every preceding byte
// Version 1 files (networks q and xi, no Adam steps, no metric sums) still load: Off-GLADIUS
// and CQL ones resume exactly (their Adam steps follow from the iteration), OptiDICE ones
// evaluate but cannot resume (version 1 did not store the w network).
// Written to "<file>.tmp" and renamed, so a reader never sees a partial checkpoint.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "gladius/backend.hpp"
#include "gladius/dataset.hpp"
#include "gladius/trainer.hpp"
#include "gladius/trainer_state.hpp"

namespace gladius {

inline constexpr std::uint32_t kCheckpointVersion = 2;
inline constexpr std::uint32_t kOldestCheckpointVersion = 1;

struct Checkpoint {
  // The run's settings: which algorithm wrote it, and everything make_trainer needs.
  AlgoConfig config;
  TrainerState state;
  // The format version the file was read from (kCheckpointVersion for one made in memory).
  std::uint32_t format_version = kCheckpointVersion;
  // Empty, or why this checkpoint cannot resume training (it still evaluates).
  std::string not_resumable;

  Algo algo() const { return algo_of(config); }
  const TrainerConfig& common() const { return common_config(config); }
  int replicas() const { return state.replicas; }
  std::int64_t iteration() const { return state.iteration; }
  // The acting network (state.networks[0]): what `gladius q` and `gladius eval` read.
  const NetworkState& acting_network() const { return state.networks.at(0); }
};

// Save full state: the trainer's config and save_state() (waits for the backend).
Checkpoint make_checkpoint(const Trainer& trainer);
void save_checkpoint(const std::filesystem::path& file, const Checkpoint& checkpoint);
// Throws std::runtime_error naming the file and the defect (bad magic, a version it does not
// read, truncated, checksum mismatch, inconsistent sizes, non-finite weights).
Checkpoint load_checkpoint(const std::filesystem::path& file);
// A file is itself; a run folder means its latest checkpoint (highest iteration in
// checkpoint-<iteration>.gckpt). Throws when none is found.
std::filesystem::path resolve_checkpoint(const std::filesystem::path& file_or_dir);

// Restore full state: puts the checkpoint's state into `trainer`, which must be of the
// checkpoint's algorithm and built from its config (and the run's dataset); training then
// continues exactly as the saved run would have. Throws std::invalid_argument naming what does
// not match, or why the checkpoint cannot resume.
void restore_checkpoint(Trainer& trainer, const Checkpoint& checkpoint);
// make_trainer(checkpoint.config) on `data`, then restore_checkpoint: the saved run, ready to
// continue. To train it further than the saved config's iterations, change config first.
std::unique_ptr<Trainer> resume_trainer(Backend& backend, const Dataset& data,
                                        const Checkpoint& checkpoint);

}  // namespace gladius
