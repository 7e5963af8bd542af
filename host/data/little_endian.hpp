// An unsigned little-endian integer of 1 to 8 bytes, whatever the host's byte order: HDF5 stores
// every field of its structures so (docs/DESIGN.md section 7). Callers bound `bytes` and keep p
// within the structure they read.
#pragma once

#include <cstddef>
#include <cstdint>

namespace gladius::data_detail {

inline std::uint64_t little_endian(const unsigned char* p, std::size_t bytes) {
  std::uint64_t v = 0;
  for (std::size_t i = bytes; i-- > 0;) v = (v << 8) | p[i];
  return v;
}

}  // namespace gladius::data_detail
