// A sweep grid (`gladius sweep --grid FILE.toml`): its parsing, its expansion into runs in a
// fixed order, the shards of a Slurm job array, and the packing of runs into trainers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "gladius/trainer.hpp"

namespace gladius {

// One [[dataset]] entry: the environment it comes from ("none": no evaluation), the Minari
// dataset to train on, and the label that run names start with (default: env).
struct SweepDataset {
  // `path` is the file's path joined to the grid file's folder; `given` is it as written, which
  // names a Minari dataset id when no such file exists (DESIGN.md section 7).
  std::string env, path, label, given;
};

// The grid as written. Empty lists (never allowed in the file) mean "the algorithm's
// per-environment default"; absent scalars likewise.
struct SweepGrid {
  std::vector<Algo> algos;
  std::vector<SweepDataset> datasets;
  std::vector<float> lr_q, lr_xi, lambda, cql_alpha;
  std::vector<std::uint64_t> seeds = {0};
  std::optional<std::int64_t> iterations, log_every, eval_every;
  std::optional<int> batch, xi_steps, eval_episodes;
  std::optional<std::vector<int>> hidden;
};

// Reads a grid file. Relative dataset paths are taken relative to the grid file's folder, so a
// grid and its data can move together. Throws std::invalid_argument naming the file and key.
SweepGrid load_sweep_grid(const std::filesystem::path& file);

// One grid point. Its id is its index in the full expansion, so it is the same in every shard.
struct SweepRun {
  std::size_t id = 0;
  std::size_t dataset = 0;  // index into SweepGrid::datasets
  Algo algo = Algo::kOffGladius;
  float lr_q = 0, lr_xi = 0, lambda = 0;
  std::optional<float> lr_xi_used, lambda_used;  // absent where the algorithm ignores them
  std::optional<float> cql_alpha;                // CQL only
  std::uint64_t seed = 0;
  std::string name;
};

// The full expansion, in this order (outermost first): dataset, algo, cql_alpha (CQL only),
// lr_q, lr_xi (not for CQL, which has no xi network), lambda (Off-GLADIUS only: the others
// read it only for softmax evaluation, which a sweep does not do), seed. Values an algorithm
// does not read are not expanded for it, so no two runs train the same thing.
std::vector<SweepRun> expand_sweep(const SweepGrid& grid);

// Shard i of N takes the runs whose id % N == i: every run lies in exactly one shard, and the
// shards stay balanced whatever the grid's shape.
std::vector<SweepRun> shard_runs(const std::vector<SweepRun>& runs, std::size_t index,
                                 std::size_t count);
// "i/N" -> {i, N}; throws std::invalid_argument unless 0 <= i < N.
std::pair<std::size_t, std::size_t> parse_shard(const std::string& text);

// Runs that differ only in per-replica values (seed, lr_q, lr_xi, lambda) share one trainer:
// a group is (dataset, algo, cql_alpha), in order of its first run.
std::vector<std::vector<SweepRun>> pack_runs(const std::vector<SweepRun>& runs);

// Shortest text that reads back as the same float ("0.0003", "1").
std::string format_float(float value);

}  // namespace gladius
