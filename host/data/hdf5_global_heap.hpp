// The file's global heap collections, walked before HDF5 reads any variable-length string, such
// as the root attributes Minari 0.4 keeps its spaces in.
//
// HDF5 1.10.8 (Debian 12's libhdf5-103) trusts a collection's bytes when it reads a string
// out of it: an object with index 0 and size 0 makes its walk of the collection stop advancing
// (a hang inside H5Aread), a collection smaller than the format's 4 KiB makes it hand out
// objects it never decoded, an object reaching past its collection is copied from beyond the
// buffer, and an object longer than the attribute's recorded length overruns the buffer sized
// by that length. Later HDF5 releases refuse some of these. gladius walks every collection the
// same way first, and checks each string's stored reference (read_vlen_reference) against it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

namespace gladius::data_detail {

class GlobalHeapIndex {
 public:
  // Finds every collection of `file` by its "GCOL" signature and walks it. `length_bytes` is
  // the file's "size of lengths" (8 in files HDF5 and h5py write by default).
  GlobalHeapIndex(const std::filesystem::path& file, std::uintmax_t file_bytes,
                  std::size_t length_bytes);

  // "" when every collection walked to its end with each object inside it, otherwise where
  // and what is wrong.
  const std::string& problem() const { return problem_; }

  // "" when a variable-length value of `bytes` bytes stored as object `index` of the
  // collection at file offset `collection` is exactly such an object, otherwise what is
  // wrong. A zero-length value refers to no object.
  std::string check_reference(std::uint64_t collection, std::uint64_t index,
                              std::uint64_t bytes) const;

 private:
  std::map<std::uint64_t, std::map<std::uint64_t, std::uint64_t>> sizes_;  // offset, index
  std::string problem_;
};

}  // namespace gladius::data_detail
