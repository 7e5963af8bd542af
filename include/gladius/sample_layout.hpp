// The sampler's data: the dataset as the backend holds it, where each stream's rows go
// (SampleLayout, the one statement of that rule), and the arguments of
// Backend::sample_transitions (docs/DESIGN.md sections 1.10 and 2.6).
#pragma once

#include <cstddef>
#include <cstdint>

#include "gladius/host_device.hpp"

namespace gladius {

// The sampler indexes rows with 32-bit Philox draws (uniform_below), so a dataset holds fewer
// than 2^32 rows.
inline constexpr std::int64_t kMaxDatasetRows = 0xffffffffLL;

// A dataset resident in device memory: n transitions, shared by all replicas.
struct DatasetView {
  std::int64_t size = 0;
  int obs_dim = 0;
  const float* obs = nullptr;       // size x obs_dim
  const float* next_obs = nullptr;  // size x obs_dim
  const std::int32_t* action = nullptr;
  const float* reward = nullptr;
  const float* mask = nullptr;  // 1 - terminated
};

// Where the sampler puts the rows of S consecutive streams of B transitions, per replica, in
// floats of obs_dim each (see SampleArgs): stream j's s rows from row j B, its s' rows from row
// (S + (j + 1) % S) B. So the last stream's [s; s'] is contiguous and the s' rows of streams
// 0 .. S - 2 follow one another from next_obs_row(0) on. The kernels, the CPU backend and the
// trainers all compute offsets here.
struct SampleLayout {
  int batch = 0;
  int obs_dim = 0;
  int streams = 1;

  // Floats of one replica's observation block (2 S B rows).
  GLADIUS_HOST_DEVICE std::size_t replica_floats() const {
    return std::size_t(2) * std::size_t(streams) * std::size_t(batch) * std::size_t(obs_dim);
  }
  // First row of stream j's s rows, and of its s' rows, inside a replica's block.
  GLADIUS_HOST_DEVICE std::size_t obs_row(int j) const {
    return std::size_t(j) * std::size_t(batch);
  }
  GLADIUS_HOST_DEVICE std::size_t next_obs_row(int j) const {
    return std::size_t(streams + (j + 1) % streams) * std::size_t(batch);
  }
  // Offset of stream j of replica r in the stream-major action, reward and mask arrays.
  GLADIUS_HOST_DEVICE std::size_t meta_offset(int j, int r, int replicas) const {
    return (std::size_t(j) * std::size_t(replicas) + std::size_t(r)) * std::size_t(batch);
  }
};

// Draw `batch` indices per replica and stream with Philox (gladius/philox.hpp: key = seeds[r],
// counter = (row, stream, *iteration)) and gather the rows, for the `streams` consecutive
// streams stream, stream + 1, ..., stream + streams - 1 (relative index j = 0 .. S - 1, S =
// streams). obs_pair holds, per replica, 2 S B rows of obs_dim floats:
//   rows [j B, (j + 1) B):                 the s rows of stream j,
//   rows [(S + (j + 1) % S) B, ... + B):   its s' rows,
// so the last stream's [s; s'] is contiguous (one forward covers both) and the s' rows of streams
// 0 .. S - 2 follow it contiguously (one forward covers all of them). With S = 1 this is [s; s'].
// action, reward and mask are stream-major: stream j of replica r at (j R + r) B.
struct SampleArgs {
  int replicas = 0;
  int batch = 0;
  const std::uint64_t* seeds = nullptr;     // R
  const std::int64_t* iteration = nullptr;  // one counter
  std::uint32_t stream = 0;
  float* obs_pair = nullptr;       // R x 2 S B x obs_dim
  std::int32_t* action = nullptr;  // S x R x B
  float* reward = nullptr;         // S x R x B
  float* mask = nullptr;           // S x R x B
  int streams = 1;                 // S >= 1

  GLADIUS_HOST_DEVICE SampleLayout layout(int obs_dim) const {
    return SampleLayout{batch, obs_dim, streams};
  }

  // Checks the arguments and the dataset (fewer than kMaxDatasetRows rows); Throws
  // std::invalid_argument naming the operation, the field and what it must be.
  void validate(const DatasetView& data) const;
};

}  // namespace gladius
