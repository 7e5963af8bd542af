// FNV-1a 64, the checksum of gladius's binary files (as in host/core/checkpoint.cpp).
#pragma once

#include <cstddef>
#include <cstdint>

namespace gladius::eval {

inline std::uint64_t fnv1a64(const char* data, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 0x100000001b3ull;
  }
  return h;
}

}  // namespace gladius::eval
