// Discrete-CQL math: the loss gradient against central finite differences in float64, at the
// output layer (both Huber regimes) and through the Q network; the CPU backend's op against
// the float64 batch reference; the copy_device and add_to ops.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/cql.hpp"
#include "gladius/mlp.hpp"
#include "host/cpu/cql_reference.hpp"
#include "host/cpu/mlp_reference.hpp"
#include "tests/cpu/core/test_support.hpp"

namespace gladius {
namespace {

using test::central_difference;
using test::random_vector;
using test::relative_error;

struct CqlBatch {
  int batch = 0, actions = 0;
  double gamma = 0.9, alpha = 0.7;
  std::vector<double> q, q_next, q_target, reward, mask;
  std::vector<std::int32_t> action;
};

// reward_scale > 1 pushes most TD errors past the Huber threshold.
CqlBatch make_batch(int batch, int actions, std::uint64_t seed, double reward_scale) {
  CqlBatch b;
  b.batch = batch;
  b.actions = actions;
  const std::size_t n = static_cast<std::size_t>(batch) * static_cast<std::size_t>(actions);
  b.q = random_vector<double>(n, seed, -2.0, 2.0);
  b.q_next = random_vector<double>(n, seed + 1, -2.0, 2.0);
  b.q_target = random_vector<double>(n, seed + 2, -2.0, 2.0);
  b.reward =
      random_vector<double>(static_cast<std::size_t>(batch), seed + 3, -reward_scale, reward_scale);
  const auto u = random_vector<double>(static_cast<std::size_t>(batch), seed + 4, 0.0, 1.0);
  for (int i = 0; i < batch; ++i) {
    b.mask.push_back(u[static_cast<std::size_t>(i)] < 0.2 ? 0.0 : 1.0);
    b.action.push_back(static_cast<std::int32_t>(u[static_cast<std::size_t>(i)] * actions));
  }
  return b;
}

double batch_loss(const CqlBatch& b, const std::vector<double>& q, std::vector<double>* grad) {
  std::vector<double> scratch(q.size());
  return cpu::cql_batch<double>(b.batch, b.actions, b.gamma, b.alpha, q.data(), b.q_next.data(),
                                b.q_target.data(), b.action.data(), b.reward.data(), b.mask.data(),
                                grad != nullptr ? grad->data() : scratch.data())
      .loss;
}

void expect_output_gradient(double reward_scale, std::uint64_t seed) {
  CqlBatch b = make_batch(16, 4, seed, reward_scale);
  std::vector<double> grad(b.q.size());
  batch_loss(b, b.q, &grad);
  for (std::size_t k = 0; k < b.q.size(); ++k) {
    const double fd = central_difference([&] { return batch_loss(b, b.q, nullptr); }, b.q[k], 1e-6);
    EXPECT_LT(relative_error(grad[k], fd, 1e-8), 1e-6)
        << "entry " << k << " analytic " << grad[k] << " fd " << fd;
  }
}

TEST(CqlLoss, OutputGradientMatchesFiniteDifferencesInTheQuadraticRegime) {
  expect_output_gradient(0.1, 11);
}

TEST(CqlLoss, OutputGradientMatchesFiniteDifferencesInTheLinearRegime) {
  expect_output_gradient(20.0, 12);
}

TEST(CqlLoss, RowValuesFollowTheDefinition) {
  // Q(s) = (1, 2), a = 0; Q(s') picks action 1, whose target value is 3; r = 0.5, gamma 0.5.
  const double q_s[] = {1.0, 2.0}, q_next[] = {0.0, 1.0}, q_target[] = {10.0, 3.0};
  double grad[2];
  const auto row = cql_row<double>(q_s, q_next, q_target, 2, 0, 0.5, 1.0, 0.5, 2.0, 1.0, grad);
  const double delta = 1.0 - (0.5 + 0.5 * 3.0);  // -1: the Huber threshold
  const double lse = std::log(std::exp(1.0) + std::exp(2.0));
  EXPECT_NEAR(row.conservative, lse - 1.0, 1e-12);
  EXPECT_NEAR(row.loss, 0.5 * delta * delta + 2.0 * (lse - 1.0), 1e-12);
  EXPECT_DOUBLE_EQ(row.q_sa, 1.0);
  const double p0 = std::exp(1.0) / (std::exp(1.0) + std::exp(2.0));
  EXPECT_NEAR(grad[0], delta + 2.0 * (p0 - 1.0), 1e-12);
  EXPECT_NEAR(grad[1], 2.0 * (1.0 - p0), 1e-12);
}

TEST(CqlLoss, NetworkGradientMatchesFiniteDifferences) {
  const MlpLayout layout(MlpSpec{3, {5, 4}, 3});
  const int rows = 12;
  CqlBatch b = make_batch(rows, 3, 21, 1.0);
  const auto obs = random_vector<double>(static_cast<std::size_t>(rows) * 3, 22);
  auto params = random_vector<double>(layout.stride(), 23, -0.8, 0.8);
  std::vector<double> hidden(static_cast<std::size_t>(rows) * layout.hidden_total());
  auto loss_at = [&](std::vector<double>* grad_q) {
    std::vector<double> q(static_cast<std::size_t>(rows) * 3);
    cpu::mlp_forward_reference<double>(layout, rows, params.data(), obs.data(), hidden.data(),
                                       q.data());
    return batch_loss(b, q, grad_q);
  };
  std::vector<double> grad_q(static_cast<std::size_t>(rows) * 3), grad_params(layout.stride());
  loss_at(&grad_q);
  cpu::mlp_backward_reference<double>(layout, rows, params.data(), obs.data(), hidden.data(),
                                      grad_q.data(), grad_params.data(), nullptr);
  for (std::size_t k = 0; k < params.size(); ++k) {
    const double fd = central_difference([&] { return loss_at(nullptr); }, params[k], 1e-6);
    EXPECT_LT(relative_error(grad_params[k], fd, 1e-7), 1e-5) << "parameter " << k;
  }
}

TEST(CqlLoss, CpuBackendMatchesTheFloat64Reference) {
  const int R = 2, B = 33, A = 5;
  std::vector<float> q, q_next, q_target, reward, mask;
  std::vector<std::int32_t> action;
  std::vector<CqlBatch> per_replica;
  for (int r = 0; r < R; ++r) {
    per_replica.push_back(make_batch(B, A, 40 + static_cast<std::uint64_t>(r), 2.0));
    const CqlBatch& b = per_replica.back();
    for (double x : b.q) q.push_back(static_cast<float>(x));
    for (double x : b.q_next) q_next.push_back(static_cast<float>(x));
    for (double x : b.q_target) q_target.push_back(static_cast<float>(x));
    for (double x : b.reward) reward.push_back(static_cast<float>(x));
    for (double x : b.mask) mask.push_back(static_cast<float>(x));
    action.insert(action.end(), b.action.begin(), b.action.end());
  }
  auto backend = make_cpu_backend(1);
  std::vector<float> grad(q.size()), metrics(static_cast<std::size_t>(R) * kNumMetrics, 0.0f);
  CqlArgs args;
  args.replicas = R;
  args.batch = B;
  args.actions = A;
  args.gamma = 0.9f;
  args.alpha = 0.7f;
  args.q = q.data();
  args.q_next = q_next.data();
  args.q_target_next = q_target.data();
  args.action = action.data();
  args.reward = reward.data();
  args.mask = mask.data();
  args.grad_q = grad.data();
  args.metrics = metrics.data();
  backend->cql_loss(args);  // the CPU backend's "device" memory is host memory
  for (int r = 0; r < R; ++r) {
    CqlBatch b = per_replica[static_cast<std::size_t>(r)];
    // The float inputs, in double, so only the arithmetic differs.
    const std::size_t off = static_cast<std::size_t>(r) * B * A;
    for (std::size_t k = 0; k < b.q.size(); ++k) {
      b.q[k] = q[off + k];
      b.q_next[k] = q_next[off + k];
      b.q_target[k] = q_target[off + k];
    }
    for (int i = 0; i < B; ++i) b.reward[static_cast<std::size_t>(i)] = reward[r * B + i];
    std::vector<double> ref_grad(b.q.size()), scratch(b.q.size());
    const auto ref =
        cpu::cql_batch<double>(B, A, 0.9, 0.7, b.q.data(), b.q_next.data(), b.q_target.data(),
                               b.action.data(), b.reward.data(), b.mask.data(), ref_grad.data());
    const float* m = metrics.data() + r * kNumMetrics;
    EXPECT_NEAR(m[kDescentLossSum], ref.loss, 1e-5 * (1 + std::abs(ref.loss)));
    EXPECT_NEAR(m[kAscentLossSum], ref.conservative, 1e-5 * (1 + std::abs(ref.conservative)));
    EXPECT_NEAR(m[kMeanQSum], ref.mean_q, 1e-5);
    EXPECT_EQ(m[kDescentSteps], 1.0f);
    EXPECT_EQ(m[kAscentSteps], 1.0f);
    for (std::size_t k = 0; k < ref_grad.size(); ++k)
      EXPECT_NEAR(grad[off + k], ref_grad[k], 1e-6) << "replica " << r << " entry " << k;
  }
}

TEST(CopyDevice, CopiesBytesBetweenBackendArrays) {
  auto backend = make_cpu_backend(1);
  const std::vector<float> values = {1.0f, -2.0f, 3.5f, 0.25f};
  auto src = backend->allocate_array<float>(values.size());
  auto dst = backend->allocate_array<float>(values.size());
  backend->copy_to_device(src.data(), values.data(), values.size() * sizeof(float));
  backend->copy_device(dst.data(), src.data(), values.size() * sizeof(float));
  std::vector<float> out(values.size());
  backend->copy_to_host(out.data(), dst.data(), out.size() * sizeof(float));
  EXPECT_EQ(out, values);
}

TEST(AddTo, AccumulatesElementWise) {
  auto backend = make_cpu_backend(1);
  const std::vector<float> a = {1.0f, 2.0f, -3.0f}, b = {0.5f, -2.0f, 4.0f};
  auto dst = backend->allocate_array<float>(a.size());
  auto src = backend->allocate_array<float>(b.size());
  backend->copy_to_device(dst.data(), a.data(), a.size() * sizeof(float));
  backend->copy_to_device(src.data(), b.data(), b.size() * sizeof(float));
  backend->add_to(dst.data(), src.data(), a.size());
  std::vector<float> out(a.size());
  backend->copy_to_host(out.data(), dst.data(), out.size() * sizeof(float));
  EXPECT_EQ(out, (std::vector<float>{1.5f, 0.0f, 1.0f}));
}

}  // namespace
}  // namespace gladius
