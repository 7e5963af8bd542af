// How much memory a dataset of an HDF5 file may make its reader allocate, decided before any
// of it is read.
//
// A dataset's shape is only a claim: a few-KB file can declare 1e8 rows backed by nothing
// (unallocated chunks read back as fill values) or by storage beyond its end. A reader that
// believes the shape allocates gigabytes. StorageBudget admits a dataset only when the bytes
// the file really holds for it could hold the shape, and when all admitted datasets together
// fit in the file, so what a file makes gladius allocate is bounded by the file's own size
// (times the largest ratio of the one compressor allowed).
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <string>

namespace gladius::data_detail {

class StorageBudget {
 public:
  explicit StorageBudget(std::uintmax_t file_bytes) : file_bytes_(file_bytes) {}

  // Checks one dataset whose shape and type make `logical_bytes` bytes of data. Returns ""
  // when it may be read, otherwise what is wrong (for the caller to prefix with file and
  // dataset path): storage outside the file (external files, virtual datasets), a filter
  // other than gzip/shuffle/fletcher32 or one this HDF5 lacks, chunks too large to buffer,
  // storage larger than what is left of the file, or a shape the storage cannot hold.
  std::string admit(hid_t dataset, std::uintmax_t logical_bytes);

  // Largest chunk of a filtered dataset gladius reads: HDF5 allocates a whole chunk to run
  // the filters, and h5py's chunks are at most 1 MiB.
  static constexpr std::uintmax_t kMaxFilteredChunkBytes = std::uintmax_t{64} << 20;
  // deflate's largest compression ratio (zlib's documented limit, 1032:1): how many bytes
  // of data one stored byte of a gzip-filtered chunk can decode to.
  static constexpr std::uintmax_t kDeflateExpansion = 1032;

 private:
  std::uintmax_t file_bytes_;
  std::uintmax_t used_bytes_ = 0;
};

}  // namespace gladius::data_detail
