// The environments' random stream: Philox4x32-10 keyed by the reset seed, counting draws.
//
// A counter-based generator makes every draw a pure function of (seed, draw index), portable
// across compilers and standard libraries (std::uniform_real_distribution is not), and reuses
// the generator the sampler already tests against known answers.
#pragma once

#include <cstdint>

#include "gladius/philox.hpp"

namespace gladius::envs {

// Stream tags: one seed keys independent streams for an environment and for the policies
// acting in it, so a random policy seeded like its environment does not replay its draws.
enum class RngStream : std::uint32_t {
  kEnvironment = 0x656e7673u,   // "envs"
  kRandomPolicy = 0x706c6379u,  // "plcy"
  kExploration = 0x65707331u,   // "eps1"
};

class EnvRng {
 public:
  explicit EnvRng(RngStream stream) : stream_(static_cast<std::uint32_t>(stream)) {}

  void seed(std::uint64_t seed) {
    key_ = seed;
    counter_ = 0;
    has_spare_ = false;
  }

  // Uniform in [0, 1) on the grid of 2^-53, as numpy's Generator.random() draws.
  double uniform01() { return static_cast<double>(next64() >> 11) * kTwoToMinus53; }

  // Uniform in [low, high) by numpy's own formula low + (high - low) * U.
  double uniform(double low, double high) { return low + (high - low) * uniform01(); }

  // Uniform integer in [0, n), n > 0.
  int below(int n) {
    return static_cast<int>(
        uniform_below(static_cast<std::uint32_t>(next64() >> 32), static_cast<std::uint32_t>(n)));
  }

 private:
  static constexpr double kTwoToMinus53 = 1.0 / 9007199254740992.0;

  std::uint64_t next64() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const Philox4x32 c{{static_cast<std::uint32_t>(counter_),
                        static_cast<std::uint32_t>(counter_ >> 32), stream_, 0u}};
    ++counter_;
    const Philox4x32 r = philox4x32_10(c, key_);
    spare_ = (static_cast<std::uint64_t>(r.v[3]) << 32) | r.v[2];
    has_spare_ = true;
    return (static_cast<std::uint64_t>(r.v[1]) << 32) | r.v[0];
  }

  std::uint32_t stream_;  // third counter word: also keeps clear of the dataset sampler's draws
  std::uint64_t key_ = 0;
  std::uint64_t counter_ = 0;
  std::uint64_t spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace gladius::envs
