// Counter-based draws for the policies' own randomness: one Philox4x32-10 block per
// (episode seed, stream, step), so a slot's draws at a step are a pure function of the episode
// and the step, whichever slot or batch the episode runs in.
#pragma once

#include <cstdint>

#include "gladius/philox.hpp"

namespace gladius::eval {

// Stream tags (third counter word), distinct from the environments' (host/envs/env_rng.hpp) so
// a policy seeded like its environment does not replay the environment's draws.
enum class PolicyStream : std::uint32_t {
  kSoftmax = 0x736f6674u,     // "soft"
  kPpoAction = 0x70706f61u,   // "ppoa"
  kPpoShuffle = 0x70706f73u,  // "ppos"
};

inline Philox4x32 policy_draw(std::uint64_t seed, PolicyStream stream, std::uint64_t step) {
  const Philox4x32 counter{{static_cast<std::uint32_t>(step),
                            static_cast<std::uint32_t>(step >> 32),
                            static_cast<std::uint32_t>(stream), 0u}};
  return philox4x32_10(counter, seed);
}

// Uniform in [0, 1) from 32 bits (the grid of 2^-32).
inline double unit_interval(std::uint32_t bits) {
  return static_cast<double>(bits) * (1.0 / 4294967296.0);
}

// Index drawn from `probs` (n entries summing to about 1) by inverse CDF at u in [0, 1); rounding
// that leaves u past the last partial sum picks the last action with non-zero probability.
template <class T>
int sample_categorical(const T* probs, int n, double u) {
  double cumulative = 0;
  int last_positive = 0;
  for (int a = 0; a < n; ++a) {
    if (probs[a] <= T(0)) continue;
    last_positive = a;
    cumulative += static_cast<double>(probs[a]);
    if (u < cumulative) return a;
  }
  return last_positive;
}

}  // namespace gladius::eval
