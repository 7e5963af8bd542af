// Adam against its formula (Kingma & Ba 2015, Algorithm 1), through the backend.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "gladius/adam.hpp"
#include "gladius/backend.hpp"
#include "tests/cpu/core/test_support.hpp"

namespace gladius {
namespace {

TEST(Adam, FirstStepMovesEachParameterByTheLearningRate) {
  // At t = 1, m_hat = g and v_hat = g^2, so the step is lr * g / (|g| + eps) ~ lr * sign(g).
  float p = 1.0f, m = 0.0f, v = 0.0f;
  adam_update<float>(p, m, v, 0.5f, 0.1f, 0.9f, 0.999f, 1e-8f, adam_bias_correction(0.9f, 1),
                     adam_bias_correction(0.999f, 1));
  EXPECT_NEAR(p, 0.9f, 1e-6f);
  EXPECT_NEAR(m, 0.05f, 1e-7f);
  EXPECT_NEAR(v, 0.00025f, 1e-8f);  // (1 - beta2) rounds to float: 0.00099999
}

TEST(Adam, BackendMatchesTheFormulaOverManySteps) {
  auto backend = make_cpu_backend(2);
  constexpr int kReplicas = 2;
  constexpr std::size_t kStride = 64;
  const auto init = test::random_vector<float>(kReplicas * kStride, 61);
  auto params = backend->allocate_array<float>(kReplicas * kStride);
  auto grads = backend->allocate_array<float>(kReplicas * kStride);
  auto m = backend->allocate_array<float>(kReplicas * kStride);
  auto v = backend->allocate_array<float>(kReplicas * kStride);
  auto step = backend->allocate_array<std::int64_t>(1);
  auto clock = backend->allocate_array<std::int64_t>(1);
  auto sizes = backend->allocate_array<StepSize>(kReplicas);
  const StepSize host_sizes[kReplicas] = {{1e-2f, 0.0f, 0, 0}, {0.5f, 10.0f, 1, 0}};
  backend->copy_to_device(sizes.data(), host_sizes, sizeof(host_sizes));
  backend->copy_to_device(params.data(), init.data(), init.size() * sizeof(float));

  // Independent float64 implementation of the same update.
  std::vector<double> p(init.begin(), init.end()), mm(init.size(), 0), vv(init.size(), 0);
  const AdamConfig cfg;
  for (int t = 1; t <= 25; ++t) {
    const auto g = test::random_vector<float>(init.size(), 100 + t);
    backend->copy_to_device(grads.data(), g.data(), g.size() * sizeof(float));
    backend->adam_step(AdamArgs{kReplicas, kStride, params.data(), grads.data(), m.data(), v.data(),
                                sizes.data(), cfg, step.data(), clock.data()});
    backend->increment(clock.data());
    for (std::size_t i = 0; i < p.size(); ++i) {
      const StepSize& s = host_sizes[i / kStride];
      const double lr = s.inverse_time ? s.c1 / (double(s.c2) + t) : s.c1;
      mm[i] = 0.9 * mm[i] + 0.1 * g[i];
      vv[i] = 0.999 * vv[i] + 0.001 * double(g[i]) * g[i];
      const double mh = mm[i] / (1 - std::pow(0.9, t)), vh = vv[i] / (1 - std::pow(0.999, t));
      p[i] -= lr * mh / (std::sqrt(vh) + 1e-8);
    }
  }
  EXPECT_EQ(*step.data(), 25);
  for (std::size_t i = 0; i < p.size(); ++i) {
    ASSERT_NEAR(params.data()[i], p[i], 1e-5 * (1 + std::abs(p[i]))) << "parameter " << i;
  }
}

}  // namespace
}  // namespace gladius
