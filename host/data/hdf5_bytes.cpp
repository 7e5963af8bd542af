// The reading the HDF5 pre-checks share (hdf5_bytes.hpp): refusals and checked arithmetic.
#include "host/data/hdf5_bytes.hpp"

#include <utility>

namespace gladius::data_detail {

[[noreturn]] void damaged(std::string what) {
  throw Refusal{true, std::move(what)};
}
[[noreturn]] void unsupported(std::string what) {
  throw Refusal{false, std::move(what)};
}

[[noreturn]] void unknown_version(const std::string& what, std::uint64_t version,
                                  const char* known) {
  unsupported("has " + what + " of version " + std::to_string(version) +
              ", which HDF5 1.10 does not read (it reads " + known +
              "; the file is damaged or was written by a newer HDF5)");
}

std::string str(std::uint64_t v) {
  return std::to_string(v);
}

std::uint64_t checked_add(std::uint64_t a, std::uint64_t b, const std::string& what) {
  std::uint64_t out = 0;
  if (__builtin_add_overflow(a, b, &out)) damaged(what + " lies beyond any file's addresses");
  return out;
}

std::uint64_t checked_mul(std::uint64_t a, std::uint64_t b, const std::string& what) {
  std::uint64_t out = 0;
  if (__builtin_mul_overflow(a, b, &out)) damaged(what + " is larger than any file");
  return out;
}

unsigned log2_floor(std::uint64_t v) {
  return v == 0 ? 0 : 63u - unsigned(__builtin_clzll(v));
}

std::size_t bytes_to_encode(std::uint64_t max) {
  return log2_floor(max) / 8 + 1;
}

}  // namespace gladius::data_detail
