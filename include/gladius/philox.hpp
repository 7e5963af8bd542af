// Philox4x32-10 counter-based generator (Salmon et al., SC'11), identical on host and device.
//
// Every random draw in gladius is a pure function of (key, counter): the sampler keys it by
// the replica's seed and counts by (row, step, iteration), so a CUDA-graph replay, a CPU run
// and a replica trained alone or among others all draw the same batch indices.
#pragma once

#include <cstdint>

#include "gladius/host_device.hpp"

namespace gladius {

struct Philox4x32 {
  std::uint32_t v[4];
};

GLADIUS_HOST_DEVICE void philox_mulhilo(std::uint32_t a, std::uint32_t b, std::uint32_t& hi,
                                        std::uint32_t& lo) {
  const std::uint64_t p = static_cast<std::uint64_t>(a) * b;
  hi = static_cast<std::uint32_t>(p >> 32);
  lo = static_cast<std::uint32_t>(p);
}

// Ten rounds of Philox4x32 on counter c with 64-bit key k.
GLADIUS_HOST_DEVICE Philox4x32 philox4x32_10(Philox4x32 c, std::uint64_t key) {
  constexpr std::uint32_t kMul0 = 0xD2511F53u, kMul1 = 0xCD9E8D57u;
  constexpr std::uint32_t kWeyl0 = 0x9E3779B9u, kWeyl1 = 0xBB67AE85u;
  std::uint32_t k0 = static_cast<std::uint32_t>(key), k1 = static_cast<std::uint32_t>(key >> 32);
  for (int round = 0; round < 10; ++round) {
    std::uint32_t hi0, lo0, hi1, lo1;
    philox_mulhilo(kMul0, c.v[0], hi0, lo0);
    philox_mulhilo(kMul1, c.v[2], hi1, lo1);
    c = Philox4x32{{hi1 ^ c.v[1] ^ k0, lo1, hi0 ^ c.v[3] ^ k1, lo0}};
    k0 += kWeyl0;
    k1 += kWeyl1;
  }
  return c;
}

// Uniform integer in [0, n) from a 32-bit draw by the multiply-shift map (bias < n / 2^32).
GLADIUS_HOST_DEVICE std::uint32_t uniform_below(std::uint32_t bits, std::uint32_t n) {
  return static_cast<std::uint32_t>((static_cast<std::uint64_t>(bits) * n) >> 32);
}

// Uniform float in (0, 1] from a 32-bit draw: never 0, so log() is safe in Box-Muller.
GLADIUS_HOST_DEVICE float uniform_open_closed(std::uint32_t bits) {
  return (static_cast<float>(bits >> 8) + 1.0f) * (1.0f / 16777216.0f);
}

// Index of row `row` of the batch drawn for `stream` at `iteration` by the replica with `seed`.
GLADIUS_HOST_DEVICE std::uint32_t sample_index(std::uint64_t seed, std::int64_t iteration,
                                               std::uint32_t stream, std::uint32_t row,
                                               std::uint32_t dataset_size) {
  const auto it = static_cast<std::uint64_t>(iteration);
  const Philox4x32 c{
      {row, stream, static_cast<std::uint32_t>(it), static_cast<std::uint32_t>(it >> 32)}};
  return uniform_below(philox4x32_10(c, seed).v[0], dataset_size);
}

}  // namespace gladius
