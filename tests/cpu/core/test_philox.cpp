// Philox4x32-10 against the Random123 known-answer vectors, and the samplers built on it.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

#include "gladius/philox.hpp"

namespace gladius {
namespace {

struct PhiloxKat {
  std::array<std::uint32_t, 4> counter;
  std::array<std::uint32_t, 2> key;
  std::array<std::uint32_t, 4> expected;
};

TEST(Philox, MatchesRandom123KnownAnswers) {
  const PhiloxKat kats[] = {
      {{0, 0, 0, 0}, {0, 0}, {0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8}},
      {{0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff},
       {0xffffffff, 0xffffffff},
       {0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd}},
      {{0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344},
       {0xa4093822, 0x299f31d0},
       {0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}},
  };
  for (const auto& kat : kats) {
    const std::uint64_t key = (static_cast<std::uint64_t>(kat.key[1]) << 32) | kat.key[0];
    const Philox4x32 out = philox4x32_10(
        Philox4x32{{kat.counter[0], kat.counter[1], kat.counter[2], kat.counter[3]}}, key);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(out.v[i], kat.expected[i]) << "word " << i;
  }
}

TEST(Philox, SampleIndicesAreInRangeAndRoughlyUniform) {
  constexpr std::uint32_t kSize = 10;
  std::vector<int> counts(kSize, 0);
  constexpr int kDraws = 100000;
  for (int row = 0; row < kDraws; ++row) {
    const std::uint32_t index = sample_index(42, 7, 3, static_cast<std::uint32_t>(row), kSize);
    ASSERT_LT(index, kSize);
    ++counts[index];
  }
  // Each bin expects 10000 draws, standard deviation ~95: 6 sigma band.
  for (std::uint32_t i = 0; i < kSize; ++i) EXPECT_NEAR(counts[i], kDraws / kSize, 600) << i;
}

TEST(Philox, SampleIndexDependsOnEveryKeyPart) {
  const std::uint32_t base = sample_index(1, 2, 3, 4, 1u << 30);
  EXPECT_EQ(base, sample_index(1, 2, 3, 4, 1u << 30));
  EXPECT_NE(base, sample_index(9, 2, 3, 4, 1u << 30));
  EXPECT_NE(base, sample_index(1, 9, 3, 4, 1u << 30));
  EXPECT_NE(base, sample_index(1, 2, 9, 4, 1u << 30));
  EXPECT_NE(base, sample_index(1, 2, 3, 9, 1u << 30));
}

TEST(Philox, UniformOpenClosedNeverZero) {
  EXPECT_GT(uniform_open_closed(0u), 0.0f);
  EXPECT_LE(uniform_open_closed(0xffffffffu), 1.0f);
}

}  // namespace
}  // namespace gladius
