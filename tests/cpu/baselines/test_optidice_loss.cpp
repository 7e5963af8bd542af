// OptiDICE math: the soft-chi^2 pieces, every loss gradient against central finite differences
// in float64 at the output layer, and the nu gradient through the network (two backward passes
// summed, as the trainer does).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "gladius/mlp.hpp"
#include "gladius/optidice.hpp"
#include "host/cpu/mlp_reference.hpp"
#include "host/cpu/optidice_reference.hpp"
#include "tests/cpu/core/test_support.hpp"

namespace gladius {
namespace {

using test::central_difference;
using test::random_vector;
using test::relative_error;

TEST(OptiDiceMath, SoftChiSquareWeightAndDivergence) {
  // w = (f')^-1: f'(w(y)) = y, with f'(x) = log x for x < 1 and x - 1 for x >= 1.
  for (double y : {-5.0, -1.0, -0.25, 0.0, 0.25, 1.0, 4.0}) {
    const double w = soft_chi2_weight(y);
    EXPECT_NEAR(w < 1 ? std::log(w) : w - 1, y, 1e-12) << y;
    const double f = w < 1 ? w * std::log(w) - w + 1 : 0.5 * (w - 1) * (w - 1);
    EXPECT_NEAR(soft_chi2_f_of_weight(y), f, 1e-12) << y;
  }
  // Continuous at 0 (w = 1, f = 0).
  EXPECT_NEAR(soft_chi2_weight(-1e-12), soft_chi2_weight(0.0), 1e-9);
  EXPECT_NEAR(soft_chi2_f_of_weight(-1e-9), 0.0, 1e-12);
}

struct DiceBatch {
  int batch = 0, actions = 0;
  double gamma = 0.9, alpha = 0.7;
  std::vector<double> nu, nu_init, e, logits, reward, mask;
  std::vector<std::int32_t> action;
};

DiceBatch make_batch(int batch, int actions, std::uint64_t seed) {
  DiceBatch b;
  b.batch = batch;
  b.actions = actions;
  const std::size_t B = static_cast<std::size_t>(batch), n = B * static_cast<std::size_t>(actions);
  b.nu = random_vector<double>(2 * B, seed, -2.0, 2.0);
  b.nu_init = random_vector<double>(B, seed + 1, -2.0, 2.0);
  b.e = random_vector<double>(n, seed + 2, -2.0, 2.0);
  b.logits = random_vector<double>(n, seed + 3, -2.0, 2.0);
  b.reward = random_vector<double>(B, seed + 4, -1.0, 1.0);
  const auto u = random_vector<double>(B, seed + 5, 0.0, 1.0);
  for (std::size_t i = 0; i < B; ++i) {
    b.mask.push_back(u[i] < 0.2 ? 0.0 : 1.0);
    b.action.push_back(static_cast<std::int32_t>(u[i] * actions));
  }
  return b;
}

struct DiceGrads {
  std::vector<double> nu, nu_init, e, logits;
};

cpu::OptiDiceBatchResult<double> run(const DiceBatch& b, DiceGrads* g) {
  DiceGrads scratch{std::vector<double>(b.nu.size()), std::vector<double>(b.nu_init.size()),
                    std::vector<double>(b.e.size()), std::vector<double>(b.logits.size())};
  DiceGrads& out = g != nullptr ? *g : scratch;
  out.nu.resize(b.nu.size());
  out.nu_init.resize(b.nu_init.size());
  out.e.resize(b.e.size());
  out.logits.resize(b.logits.size());
  return cpu::optidice_batch<double>(b.batch, b.actions, b.gamma, b.alpha, b.nu.data(),
                                     b.nu_init.data(), b.e.data(), b.logits.data(), b.action.data(),
                                     b.reward.data(), b.mask.data(), out.nu.data(),
                                     out.nu_init.data(), out.e.data(), out.logits.data());
}

TEST(OptiDiceLoss, OutputGradientsMatchFiniteDifferences) {
  DiceBatch b = make_batch(16, 4, 31);
  DiceGrads g;
  run(b, &g);
  auto check = [&](std::vector<double>& x, const std::vector<double>& grad, auto loss,
                   const char* what) {
    for (std::size_t k = 0; k < x.size(); ++k) {
      const double fd = central_difference([&] { return loss(run(b, nullptr)); }, x[k], 1e-6);
      EXPECT_LT(relative_error(grad[k], fd, 1e-8), 1e-6) << what << " entry " << k;
    }
  };
  auto nu_loss = [](const cpu::OptiDiceBatchResult<double>& r) { return r.nu_loss; };
  auto w_loss = [](const cpu::OptiDiceBatchResult<double>& r) { return r.w_loss; };
  auto policy_loss = [](const cpu::OptiDiceBatchResult<double>& r) { return r.policy_loss; };
  check(b.nu, g.nu, nu_loss, "nu");
  check(b.nu_init, g.nu_init, nu_loss, "nu_init");
  check(b.e, g.e, w_loss, "e_phi");
  check(b.logits, g.logits, policy_loss, "logits");
}

TEST(OptiDiceLoss, NuNetworkGradientMatchesFiniteDifferences) {
  const MlpLayout layout(MlpSpec{3, {5, 4}, 1});
  const int rows = 10;
  DiceBatch b = make_batch(rows, 2, 41);
  const auto pair = random_vector<double>(static_cast<std::size_t>(2 * rows) * 3, 42);
  const auto init = random_vector<double>(static_cast<std::size_t>(rows) * 3, 43);
  auto params = random_vector<double>(layout.stride(), 44, -0.8, 0.8);
  std::vector<double> hidden_pair(static_cast<std::size_t>(2 * rows) * layout.hidden_total());
  std::vector<double> hidden_init(static_cast<std::size_t>(rows) * layout.hidden_total());
  auto loss_at = [&](DiceGrads* g) {
    cpu::mlp_forward_reference<double>(layout, 2 * rows, params.data(), pair.data(),
                                       hidden_pair.data(), b.nu.data());
    cpu::mlp_forward_reference<double>(layout, rows, params.data(), init.data(), hidden_init.data(),
                                       b.nu_init.data());
    return run(b, g).nu_loss;
  };
  DiceGrads g;
  loss_at(&g);
  std::vector<double> grad(layout.stride()), grad_init(layout.stride());
  cpu::mlp_backward_reference<double>(layout, 2 * rows, params.data(), pair.data(),
                                      hidden_pair.data(), g.nu.data(), grad.data(), nullptr);
  cpu::mlp_backward_reference<double>(layout, rows, params.data(), init.data(), hidden_init.data(),
                                      g.nu_init.data(), grad_init.data(), nullptr);
  for (std::size_t k = 0; k < params.size(); ++k) {
    const double fd = central_difference([&] { return loss_at(nullptr); }, params[k], 1e-6);
    EXPECT_LT(relative_error(grad[k] + grad_init[k], fd, 1e-7), 1e-5) << "parameter " << k;
  }
}

}  // namespace
}  // namespace gladius
