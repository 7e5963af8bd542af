// Behaviour-cloning math (gladius/behavior_cloning.hpp): the row's loss against its definition
// and its gradient against central finite differences in float64, on fresh random logits
// (ordinary and large-magnitude ones); the CPU backend's op against the float64 row function,
// loss_sum accumulating across calls. Each test prints its seed so that a failure reproduces.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/behavior_cloning.hpp"
#include "tests/cpu/core/test_support.hpp"

namespace gladius {
namespace {

using test::central_difference;
using test::random_vector;

std::uint64_t fresh_seed() {
  std::random_device device;
  return (std::uint64_t(device()) << 32) ^ device();
}

// -log softmax(z)[a] summed the long way, in long double: no shared code with the row function.
double naive_cross_entropy(const std::vector<double>& z, int action) {
  long double sum = 0;
  for (double x : z) sum += std::exp(static_cast<long double>(x));
  return static_cast<double>(std::log(sum) - static_cast<long double>(z[action]));
}

double row_loss(const std::vector<double>& z, int action) {
  std::vector<double> scratch(z.size());
  return behavior_cloning_row<double>(z.data(), static_cast<int>(z.size()), action, 1.0,
                                      scratch.data());
}

// The row's loss against its definition and its scaled gradient against central differences of
// its loss, for `trials` random rows of each width with logits uniform in [-magnitude, magnitude].
void expect_row_matches_definition(double magnitude, double step, double tolerance) {
  const std::uint64_t seed = fresh_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937_64 rng(seed);
  for (int n : {1, 2, 3, 7, 18, kMaxActions}) {
    for (int trial = 0; trial < 4; ++trial) {
      SCOPED_TRACE("n " + std::to_string(n) + " trial " + std::to_string(trial));
      std::vector<double> z =
          random_vector<double>(static_cast<std::size_t>(n), rng(), -magnitude, magnitude);
      const int action = std::uniform_int_distribution<int>(0, n - 1)(rng);
      const double scale = std::uniform_real_distribution<double>(0.01, 2.0)(rng);
      std::vector<double> grad(static_cast<std::size_t>(n));
      const double loss = behavior_cloning_row<double>(z.data(), n, action, scale, grad.data());
      const double expected = naive_cross_entropy(z, action);
      EXPECT_NEAR(loss, expected, 1e-12 * (1 + std::abs(expected)));
      EXPECT_GE(loss, 0.0);
      for (int j = 0; j < n; ++j) {
        const double fd = central_difference([&] { return row_loss(z, action); },
                                             z[static_cast<std::size_t>(j)], step);
        EXPECT_NEAR(grad[static_cast<std::size_t>(j)], scale * fd, tolerance * scale)
            << "logit " << j << " of " << n << ", action " << action;
      }
    }
  }
}

TEST(BehaviorCloningLoss, RowGradientMatchesFiniteDifferences) {
  expect_row_matches_definition(3.0, 1e-5, 1e-7);
}

TEST(BehaviorCloningLoss, RowGradientMatchesFiniteDifferencesOnLargeLogits) {
  // |z| up to 80: exp(80) overflows float, so only the max-shifted softmax stays finite.
  expect_row_matches_definition(80.0, 1e-4, 1e-6);
}

TEST(BehaviorCloningLoss, FloatRowStaysFiniteOnLargeLogits) {
  const std::uint64_t seed = fresh_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937_64 rng(seed);
  for (int n : {2, 5, kMaxActions}) {
    const std::vector<double> z =
        random_vector<double>(static_cast<std::size_t>(n), rng(), -80.0, 80.0);
    const int action = std::uniform_int_distribution<int>(0, n - 1)(rng);
    std::vector<float> zf(z.begin(), z.end()), grad(static_cast<std::size_t>(n));
    std::vector<double> zd(zf.begin(), zf.end()), grad_ref(static_cast<std::size_t>(n));
    const float loss = behavior_cloning_row<float>(zf.data(), n, action, 1.0f, grad.data());
    const double ref = behavior_cloning_row<double>(zd.data(), n, action, 1.0, grad_ref.data());
    EXPECT_NEAR(loss, ref, 1e-5 * (1 + ref)) << "n " << n;
    for (int j = 0; j < n; ++j)
      EXPECT_NEAR(grad[static_cast<std::size_t>(j)], grad_ref[static_cast<std::size_t>(j)], 1e-6);
  }
}

TEST(BehaviorCloningLoss, CpuBackendMatchesTheFloat64RowFunction) {
  const std::uint64_t seed = fresh_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937_64 rng(seed);
  const int R = 3, B = 45, A = 6;  // B not a multiple of 32
  const std::size_t rows = static_cast<std::size_t>(R) * B, n = rows * A;
  const std::vector<float> logits = random_vector<float>(n, rng(), -6.0f, 6.0f);
  std::vector<std::int32_t> action(rows);
  for (auto& a : action) a = std::uniform_int_distribution<std::int32_t>(0, A - 1)(rng);
  const std::vector<float> initial_sum = random_vector<float>(R, rng(), 0.0f, 10.0f);
  std::vector<float> grad(n, std::numeric_limits<float>::quiet_NaN());
  std::vector<float> loss_sum = initial_sum;

  auto backend = make_cpu_backend(1);  // the CPU backend's "device" memory is host memory
  BehaviorCloningArgs args;
  args.replicas = R;
  args.batch = B;
  args.actions = A;
  args.logits = logits.data();
  args.action = action.data();
  args.grad_logits = grad.data();
  args.loss_sum = loss_sum.data();
  backend->behavior_cloning_loss(args);
  const std::vector<float> grad_first = grad;
  backend->behavior_cloning_loss(args);
  EXPECT_EQ(grad, grad_first) << "grad_logits is overwritten, not accumulated";

  for (int r = 0; r < R; ++r) {
    SCOPED_TRACE("replica " + std::to_string(r));
    double mean = 0;
    for (int i = 0; i < B; ++i) {
      const std::size_t row = static_cast<std::size_t>(r) * B + static_cast<std::size_t>(i);
      // The float inputs, in double, so only the arithmetic differs.
      std::vector<double> z(logits.begin() + static_cast<std::ptrdiff_t>(row * A),
                            logits.begin() + static_cast<std::ptrdiff_t>((row + 1) * A));
      std::vector<double> ref_grad(A);
      mean += behavior_cloning_row<double>(z.data(), A, action[row], 1.0 / B, ref_grad.data());
      for (int j = 0; j < A; ++j)
        EXPECT_NEAR(grad[row * A + static_cast<std::size_t>(j)],
                    ref_grad[static_cast<std::size_t>(j)], 1e-7)
            << "row " << i << " logit " << j;
    }
    mean /= B;
    const double expected = initial_sum[static_cast<std::size_t>(r)] + 2 * mean;
    EXPECT_NEAR(loss_sum[static_cast<std::size_t>(r)], expected, 1e-5 * (1 + expected));
  }
}

}  // namespace
}  // namespace gladius
