// Soft-Bellman math: log-sum-exp stability, softmax, and every loss gradient against central
// finite differences in float64, both at the output layer and through the Q and xi networks.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "gladius/mlp.hpp"
#include "gladius/soft_bellman.hpp"
#include "host/cpu/mlp_reference.hpp"
#include "host/cpu/soft_bellman_reference.hpp"
#include "tests/cpu/core/test_support.hpp"

namespace gladius {
namespace {

using test::central_difference;
using test::random_vector;
using test::relative_error;

// lambda * log sum exp(q / lambda) in long double, shifted by the max so it is exact enough.
long double reference_soft_value(const std::vector<float>& q, long double lambda) {
  long double m = q[0];
  for (float x : q) m = std::max<long double>(m, x);
  long double sum = 0;
  for (float x : q) sum += std::exp((static_cast<long double>(x) - m) / lambda);
  return m + lambda * std::log(sum);
}

TEST(SoftValue, FiniteAndAccurateAtExtremeValues) {
  const float lambdas[] = {1e-3f, 1e-2f, 0.1f, 1.0f, 10.0f, 100.0f};
  const std::vector<std::vector<float>> rows = {
      {1e4f, -1e4f, 0.0f, 9999.0f},
      {-1e4f, -1e4f, -1e4f, -1e4f},
      {1e4f, 1e4f, 1e4f, 1e4f},
      {-1e4f, -9999.5f, -1e4f, 3.0f},
      {0.0f, 0.0f},
      {5e3f},
      {1e4f, -1e4f, 1e4f, -1e4f, 0.5f, 0.25f, -0.125f, 1e4f}};
  for (float lambda : lambdas) {
    for (const auto& q : rows) {
      const float v = soft_value(q.data(), static_cast<int>(q.size()), lambda);
      const long double ref = reference_soft_value(q, lambda);
      ASSERT_TRUE(std::isfinite(v)) << "lambda " << lambda;
      // float32 rounding of a value near 1e4 is ~1e-3 absolute; relative 1e-6.
      EXPECT_LT(std::abs(static_cast<long double>(v) - ref), 1e-6L * (1 + std::abs(ref)))
          << "lambda " << lambda << " first q " << q[0];
      // Bounds: max <= V <= max + lambda log |A|.
      const float m = row_max(q.data(), static_cast<int>(q.size()));
      EXPECT_GE(v, m - 1e-3f * (1 + std::abs(m)));
      EXPECT_LE(v, m + lambda * std::log(static_cast<float>(q.size())) + 1e-3f * (1 + std::abs(m)));
      std::vector<float> pi(q.size());
      soft_policy(q.data(), static_cast<int>(q.size()), lambda, pi.data());
      float total = 0;
      for (float p : pi) {
        ASSERT_TRUE(std::isfinite(p));
        ASSERT_GE(p, 0.0f);
        total += p;
      }
      EXPECT_NEAR(total, 1.0f, 1e-5f);
    }
  }
}

TEST(SoftValue, GradientIsTheSoftmax) {
  for (double lambda : {0.01, 0.3, 1.0, 50.0}) {
    auto q = random_vector<double>(5, 31, -2, 2);
    std::vector<double> pi(5);
    soft_policy(q.data(), 5, lambda, pi.data());
    for (int j = 0; j < 5; ++j) {
      const double fd = central_difference([&] { return soft_value(q.data(), 5, lambda); }, q[j],
                                           1e-6 * std::max(1.0, lambda));
      EXPECT_LT(relative_error(pi[j], fd, 1e-6), 1e-5) << "lambda " << lambda << " action " << j;
    }
  }
}

struct Batch {
  int batch = 6, actions = 3;
  std::vector<double> q, xi, reward, mask;
  std::vector<std::int32_t> action;
};

Batch random_batch(std::uint64_t seed) {
  Batch b;
  b.q = random_vector<double>(2 * b.batch * b.actions, seed, -3, 3);
  b.xi = random_vector<double>(b.batch * b.actions, seed + 1, -3, 3);
  b.reward = random_vector<double>(b.batch, seed + 2, -1, 1);
  b.mask = {1, 0, 1, 1, 0, 1};  // terminal rows too
  b.action = {0, 2, 1, 1, 0, 2};
  return b;
}

TEST(DescentLoss, OutputGradientsMatchCentralDifferences) {
  for (double lambda : {0.1, 1.0}) {
    Batch b = random_batch(41);
    const double gamma = 0.99;
    std::vector<double> grad(b.q.size());
    auto loss = [&] {
      std::vector<double> scratch(b.q.size());
      return cpu::descent_batch<double>(b.batch, b.actions, gamma, lambda, b.q.data(), b.xi.data(),
                                        b.action.data(), b.reward.data(), b.mask.data(),
                                        scratch.data())
          .loss;
    };
    cpu::descent_batch<double>(b.batch, b.actions, gamma, lambda, b.q.data(), b.xi.data(),
                               b.action.data(), b.reward.data(), b.mask.data(), grad.data());
    for (std::size_t k = 0; k < b.q.size(); ++k) {
      const double fd = central_difference(loss, b.q[k], 1e-6);
      ASSERT_LT(relative_error(grad[k], fd, 1e-3), 1e-5) << "q entry " << k;
    }
    // Terminal rows (mask 0) send no gradient into Q(s').
    for (int j = 0; j < b.actions; ++j) {
      EXPECT_EQ(grad[(b.batch + 1) * b.actions + j], 0.0);
      EXPECT_EQ(grad[(b.batch + 4) * b.actions + j], 0.0);
    }
  }
}

TEST(DescentLoss, ValueMatchesTheFormula) {
  Batch b = random_batch(43);
  const double gamma = 0.9, lambda = 0.5;
  std::vector<double> grad(b.q.size());
  const auto result =
      cpu::descent_batch<double>(b.batch, b.actions, gamma, lambda, b.q.data(), b.xi.data(),
                                 b.action.data(), b.reward.data(), b.mask.data(), grad.data());
  double expected = 0, q_mean = 0;
  for (int i = 0; i < b.batch; ++i) {
    const double* qn = &b.q[(b.batch + i) * b.actions];
    double sum = 0;
    for (int j = 0; j < b.actions; ++j) sum += std::exp(qn[j] / lambda);
    const double v = lambda * std::log(sum);
    const double q_sa = b.q[i * b.actions + b.action[i]];
    const double td = b.reward[i] + gamma * b.mask[i] * v - q_sa;
    const double e = b.mask[i] * v - b.xi[i * b.actions + b.action[i]];
    expected += td * td - gamma * gamma * e * e;
    q_mean += q_sa;
  }
  EXPECT_NEAR(result.loss, expected / b.batch, 1e-12);
  EXPECT_NEAR(result.mean_q, q_mean / b.batch, 1e-12);
}

TEST(AscentLoss, GradientMatchesCentralDifferences) {
  Batch b = random_batch(47);
  const double lambda = 0.3;
  std::vector<double> grad(b.xi.size());
  auto loss = [&] {
    std::vector<double> scratch(b.xi.size());
    return cpu::ascent_batch<double>(b.batch, b.actions, lambda, b.q.data() + b.batch * b.actions,
                                     b.xi.data(), b.action.data(), b.mask.data(), scratch.data());
  };
  cpu::ascent_batch<double>(b.batch, b.actions, lambda, b.q.data() + b.batch * b.actions,
                            b.xi.data(), b.action.data(), b.mask.data(), grad.data());
  for (std::size_t k = 0; k < b.xi.size(); ++k) {
    const double fd = central_difference(loss, b.xi[k], 1e-6);
    ASSERT_LT(relative_error(grad[k], fd, 1e-6), 1e-6) << "xi entry " << k;
  }
}

// The whole descent step: L(theta_Q) through Q(s)[a] AND V(s') (full residual gradient), and the
// whole ascent step D(theta_xi), each checked against central differences on the parameters.
class NetworkGradients : public ::testing::TestWithParam<MlpSpec> {};

TEST_P(NetworkGradients, DescentAndAscentParameterGradients) {
  const MlpSpec spec = GetParam();
  const MlpLayout layout(spec);
  Batch b = random_batch(53);
  const int rows = b.batch, d = spec.input_dim;
  const double gamma = 0.95, lambda = 0.7;
  const auto obs_pair = random_vector<double>(2 * rows * d, 54);
  auto q_params = random_vector<double>(layout.stride(), 55, -0.6, 0.6);
  auto xi_params = random_vector<double>(layout.stride(), 56, -0.6, 0.6);
  std::vector<double> q_hidden(2 * rows * layout.hidden_total() + 1), q_out(2 * rows * b.actions);
  std::vector<double> xi_hidden(rows * layout.hidden_total() + 1), xi_out(rows * b.actions);
  std::vector<double> grad_out(2 * rows * b.actions);

  auto descent = [&] {
    cpu::mlp_forward_reference<double>(layout, 2 * rows, q_params.data(), obs_pair.data(),
                                       q_hidden.data(), q_out.data());
    cpu::mlp_forward_reference<double>(layout, rows, xi_params.data(), obs_pair.data(),
                                       xi_hidden.data(), xi_out.data());
    return cpu::descent_batch<double>(rows, b.actions, gamma, lambda, q_out.data(), xi_out.data(),
                                      b.action.data(), b.reward.data(), b.mask.data(),
                                      grad_out.data())
        .loss;
  };
  descent();
  std::vector<double> grad_q(layout.stride());
  cpu::mlp_backward_reference<double>(layout, 2 * rows, q_params.data(), obs_pair.data(),
                                      q_hidden.data(), grad_out.data(), grad_q.data(), nullptr);
  for (const LayerSlice& l : layout.layers()) {
    for (std::size_t k = l.weight_offset; k < l.weight_offset + l.in * l.out; k += 3) {
      const double fd = central_difference(descent, q_params[k], 1e-6);
      ASSERT_LT(relative_error(grad_q[k], fd, 1e-5), 1e-5) << "Q weight " << k;
    }
    for (std::size_t k = l.bias_offset; k < l.bias_offset + l.out; ++k) {
      const double fd = central_difference(descent, q_params[k], 1e-6);
      ASSERT_LT(relative_error(grad_q[k], fd, 1e-5), 1e-5) << "Q bias " << k;
    }
  }

  auto ascent = [&] {
    cpu::mlp_forward_reference<double>(layout, rows, q_params.data(), obs_pair.data() + rows * d,
                                       q_hidden.data(), q_out.data());
    cpu::mlp_forward_reference<double>(layout, rows, xi_params.data(), obs_pair.data(),
                                       xi_hidden.data(), xi_out.data());
    return cpu::ascent_batch<double>(rows, b.actions, lambda, q_out.data(), xi_out.data(),
                                     b.action.data(), b.mask.data(), grad_out.data());
  };
  ascent();
  std::vector<double> grad_xi(layout.stride());
  cpu::mlp_backward_reference<double>(layout, rows, xi_params.data(), obs_pair.data(),
                                      xi_hidden.data(), grad_out.data(), grad_xi.data(), nullptr);
  for (std::size_t k = 0; k < layout.stride(); ++k) {
    const double fd = central_difference(ascent, xi_params[k], 1e-6);
    ASSERT_LT(relative_error(grad_xi[k], fd, 1e-5), 1e-5) << "xi parameter " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, NetworkGradients,
                         ::testing::Values(MlpSpec{4, {}, 3}, MlpSpec{4, {8, 6}, 3}));

}  // namespace
}  // namespace gladius
