// Each environment's observation_space bounds are Gymnasium's, as float32: what a dataset
// records, so that minari.load_dataset(...).observation_space == gymnasium.make(env)
// .observation_space. The literals are Gymnasium's values as Python prints them
// (env.observation_space.low.tolist()).
#include <gtest/gtest.h>

#include <limits>
#include <memory>
#include <vector>

#include "gladius/envs.hpp"

namespace gladius {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<double> widened(const std::vector<float>& v) {
  return std::vector<double>(v.begin(), v.end());
}

TEST(ObservationBounds, AreGymnasiums) {
  struct Case {
    const char* id;
    std::vector<double> low, high;
  };
  const Case cases[] = {
      {"CartPole-v1",
       {-4.800000190734863, -kInf, -0.41887903213500977, -kInf},
       {4.800000190734863, kInf, 0.41887903213500977, kInf}},
      {"Acrobot-v1",
       {-1.0, -1.0, -1.0, -1.0, -12.566370964050293, -28.274333953857422},
       {1.0, 1.0, 1.0, 1.0, 12.566370964050293, 28.274333953857422}},
      {"LunarLander-v3",
       {-2.5, -2.5, -10.0, -10.0, -6.2831854820251465, -10.0, -0.0, -0.0},
       {2.5, 2.5, 10.0, 10.0, 6.2831854820251465, 10.0, 1.0, 1.0}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.id);
    const std::unique_ptr<Env> env = make_env(c.id);
    ASSERT_EQ(env->observation_low().size(), static_cast<std::size_t>(env->observation_dim()));
    ASSERT_EQ(env->observation_high().size(), static_cast<std::size_t>(env->observation_dim()));
    EXPECT_EQ(widened(env->observation_low()), c.low);
    EXPECT_EQ(widened(env->observation_high()), c.high);
  }
}

}  // namespace
}  // namespace gladius
