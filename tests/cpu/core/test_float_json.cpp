// float_json: a float prints as its shortest decimal (run.json and checkpoint headers read as
// written, 0.99 not 0.9900000095367432) and json_float reads every float back bit for bit.
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <limits>
#include <random>
#include <string>

#include "host/core/json_fields.hpp"

namespace gladius {
namespace {

TEST(FloatJson, PrintsTheShortestDecimal) {
  EXPECT_EQ(float_json(0.99f).dump(), "0.99");
  EXPECT_EQ(float_json(3e-4f).dump(), "0.0003");
  EXPECT_EQ(float_json(1e-8f).dump(), "1e-08");
  EXPECT_EQ(float_json(1.0f).dump(), "1.0");
  EXPECT_EQ(float_json(-0.0f).dump(), "-0.0");
  // The shortest decimal of FLT_MAX lies above it; the exact value is kept so it reads back.
  EXPECT_EQ(float_json(std::numeric_limits<float>::max()).dump(), "3.4028234663852886e+38");
}

TEST(FloatJson, EveryFloatReadsBackExactly) {
  std::mt19937 rng(7);
  auto round_trips = [](float v) {
    const nlohmann::json j = nlohmann::json::parse(nlohmann::json{{"v", float_json(v)}}.dump());
    return std::bit_cast<std::uint32_t>(json_float(j, "v")) == std::bit_cast<std::uint32_t>(v);
  };
  for (int i = 0; i < 200000; ++i) {
    const float v = std::bit_cast<float>(static_cast<std::uint32_t>(rng()));
    if (!std::isfinite(v)) continue;
    ASSERT_TRUE(round_trips(v)) << std::bit_cast<std::uint32_t>(v);
  }
  for (float v :
       {std::numeric_limits<float>::denorm_min(), std::numeric_limits<float>::min(),
        std::numeric_limits<float>::max(), -std::numeric_limits<float>::max(), 0.1f, 16777217.0f}) {
    EXPECT_TRUE(round_trips(v)) << v;
  }
}

}  // namespace
}  // namespace gladius
