// The Off-GLADIUS stabilisers (docs/DESIGN.md section 12): every shape of the descent loss
// against central finite differences in float64 and against its formula written out here, the
// Adam options against a float64 implementation, the lr_decay schedule, the loss diagnostics,
// the presets, and replicas with different options training independently.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "gladius/adam.hpp"
#include "gladius/backend.hpp"
#include "gladius/off_gladius_presets.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/soft_bellman.hpp"
#include "gladius/tabular_mdp.hpp"
#include "host/core/trainer_support.hpp"
#include "host/cpu/mlp_reference.hpp"
#include "host/cpu/soft_bellman_reference.hpp"
#include "tests/cpu/core/test_support.hpp"

namespace gladius {
namespace {

using test::central_difference;
using test::random_vector;
using test::relative_error;

struct Batch {
  int batch = 16, actions = 3;
  std::vector<double> q, xi, reward, mask;
  std::vector<std::int32_t> action;
};

Batch random_batch(std::uint64_t seed) {
  Batch b;
  b.q = random_vector<double>(2 * b.batch * b.actions, seed, -3, 3);
  b.xi = random_vector<double>(b.batch * b.actions, seed + 1, -3, 3);
  b.reward = random_vector<double>(b.batch, seed + 2, -1, 1);
  for (int i = 0; i < b.batch; ++i) {
    b.mask.push_back(i % 5 == 3 ? 0.0 : 1.0);  // terminal rows too
    b.action.push_back((i * 7) % b.actions);
  }
  return b;
}

// Row i's delta = r + gamma m V(s') - Q(s)[a] and e = m V(s') - xi(s)[a], with V the soft
// value at temperature lambda, written out independently of descent_row.
struct RowTerms {
  double delta, e;
};
RowTerms row_terms(const Batch& b, int i, double gamma, double lambda) {
  const double* qn = &b.q[(b.batch + i) * b.actions];
  double sum = 0;
  for (int j = 0; j < b.actions; ++j) sum += std::exp(qn[j] / lambda);
  const double v = lambda * std::log(sum);
  return {b.reward[i] + gamma * b.mask[i] * v - b.q[i * b.actions + b.action[i]],
          b.mask[i] * v - b.xi[i * b.actions + b.action[i]]};
}

// The shape's loss written out independently of descent_row.
double expected_loss(const Batch& b, double gamma, double lambda, const DescentShape& shape) {
  auto rho = [&](double x) {
    const double k = shape.huber;
    return k > 0 && std::abs(x) > k ? 2 * k * std::abs(x) - k * k : x * x;
  };
  double total = 0;
  for (int i = 0; i < b.batch; ++i) {
    const auto [delta, e] = row_terms(b, i, gamma, lambda);
    const double correction = shape.debias_weight * gamma * gamma * rho(e);
    const double c = shape.debias_cap;
    if (c > 0 && correction > c * rho(delta)) {
      total += (1 - c) * rho(delta);
    } else {
      const double l = rho(delta) - correction;
      total += shape.abs_residual ? std::abs(l) : l;
    }
  }
  return total / b.batch;
}

const DescentShape kShapes[] = {
    {1.0f, 0.0f, 0, 0},                             // the paper
    {0.0f, 0.0f, 0, 0},                             // no bias correction: plain residual gradient
    {0.5f, 0.0f, 0, 0},     {1.0f, 0.5f, 0, 0},     // Huber on both terms
    {1.0f, 0.0f, 1, 0},                             // the authors' absolute residual
    {0.25f, 0.7f, 1, 0},    {1.0f, 0.0f, 0, 0.5f},  // the correction capped at half the TD term
    {1.0f, 0.0f, 0, 1.0f},                          // capped at the TD term: no row below 0
    {0.75f, 0.5f, 1, 0.3f},                         // the cap with Huber and the absolute residual
};

TEST(DescentShape, OutputGradientsMatchCentralDifferencesAndTheFormula) {
  const double gamma = 0.97;
  for (const DescentShape& shape : kShapes) {
    for (double lambda : {0.1, 1.0}) {
      Batch b = random_batch(71);
      std::vector<double> grad(b.q.size());
      auto loss = [&] {
        std::vector<double> scratch(b.q.size());
        return cpu::descent_batch<double>(b.batch, b.actions, gamma, lambda, b.q.data(),
                                          b.xi.data(), b.action.data(), b.reward.data(),
                                          b.mask.data(), scratch.data(), shape)
            .loss;
      };
      const auto result = cpu::descent_batch<double>(b.batch, b.actions, gamma, lambda, b.q.data(),
                                                     b.xi.data(), b.action.data(), b.reward.data(),
                                                     b.mask.data(), grad.data(), shape);
      EXPECT_NEAR(result.loss, expected_loss(b, gamma, lambda, shape), 1e-12)
          << "beta " << shape.debias_weight << " huber " << shape.huber;
      for (std::size_t k = 0; k < b.q.size(); ++k) {
        const double fd = central_difference(loss, b.q[k], 1e-6);
        ASSERT_LT(relative_error(grad[k], fd, 1e-3), 1e-5)
            << "q entry " << k << ", beta " << shape.debias_weight << " huber " << shape.huber
            << " abs " << shape.abs_residual << " cap " << shape.debias_cap << " lambda " << lambda;
      }
    }
  }
}

// The test batch exercises every branch: rows past the Huber threshold on both terms, and rows
// whose loss is negative (which abs_residual flips).
TEST(DescentShape, TheTestBatchReachesEveryBranch) {
  Batch b = random_batch(71);
  std::vector<double> grad(b.q.size());
  const auto paper = cpu::descent_batch<double>(b.batch, b.actions, 0.97, 0.1, b.q.data(),
                                                b.xi.data(), b.action.data(), b.reward.data(),
                                                b.mask.data(), grad.data(), kShapes[0]);
  EXPECT_GT(paper.negative, 0.1);
  EXPECT_LT(paper.negative, 0.9);
  const auto huber = cpu::descent_batch<double>(b.batch, b.actions, 0.97, 0.1, b.q.data(),
                                                b.xi.data(), b.action.data(), b.reward.data(),
                                                b.mask.data(), grad.data(), kShapes[3]);
  EXPECT_LT(huber.td, paper.td);  // some |delta| > 0.5
  EXPECT_LT(huber.debias, paper.debias);
}

// debias_cap c: the batch holds rows on both sides of the cap, and with c <= 1 no row's loss
// is negative, so neither is the batch's, on any batch (the plain loss is negative on some).
TEST(DescentShape, TheCapKeepsEveryRowsLossNonNegative) {
  const double gamma = 0.97, lambda = 0.1;
  Batch b = random_batch(71);
  int capped = 0, kept = 0;
  for (int i = 0; i < b.batch; ++i) {
    const auto [delta, e] = row_terms(b, i, gamma, lambda);
    (gamma * gamma * e * e > 0.5 * delta * delta ? capped : kept) += 1;
  }
  EXPECT_GT(capped, 0);
  EXPECT_GT(kept, 0);
  const DescentShape cap_at_td{1.0f, 0.0f, 0, 1.0f};
  bool some_plain_loss_negative = false;
  for (std::uint64_t seed = 100; seed < 120; ++seed) {
    Batch r = random_batch(seed);
    std::vector<double> grad(r.q.size());
    const auto plain = cpu::descent_batch<double>(r.batch, r.actions, gamma, lambda, r.q.data(),
                                                  r.xi.data(), r.action.data(), r.reward.data(),
                                                  r.mask.data(), grad.data(), kShapes[0]);
    const auto capped_loss = cpu::descent_batch<double>(
        r.batch, r.actions, gamma, lambda, r.q.data(), r.xi.data(), r.action.data(),
        r.reward.data(), r.mask.data(), grad.data(), cap_at_td);
    some_plain_loss_negative = some_plain_loss_negative || plain.loss < 0;
    EXPECT_GE(capped_loss.loss, 0.0) << "seed " << seed;
    EXPECT_GE(capped_loss.loss, plain.loss) << "seed " << seed;
    // The diagnostics describe the uncapped terms, whatever the cap does to the loss.
    EXPECT_DOUBLE_EQ(capped_loss.td, plain.td);
    EXPECT_DOUBLE_EQ(capped_loss.negative, plain.negative);
  }
  EXPECT_TRUE(some_plain_loss_negative);
}

TEST(DescentShape, DiagnosticsMatchTheirDefinitions) {
  Batch b = random_batch(73);
  const double gamma = 0.9, lambda = 0.4;
  std::vector<double> grad(b.q.size());
  const auto r =
      cpu::descent_batch<double>(b.batch, b.actions, gamma, lambda, b.q.data(), b.xi.data(),
                                 b.action.data(), b.reward.data(), b.mask.data(), grad.data());
  double td = 0, debias = 0, negative = 0, max_abs_q = 0;
  for (int i = 0; i < b.batch; ++i) {
    const auto [delta, e] = row_terms(b, i, gamma, lambda);
    td += delta * delta;
    debias += gamma * gamma * e * e;
    negative += delta * delta - gamma * gamma * e * e < 0 ? 1 : 0;
    for (int j = 0; j < b.actions; ++j) max_abs_q = std::max(max_abs_q, std::abs(b.q[i * 3 + j]));
  }
  EXPECT_NEAR(r.td, td / b.batch, 1e-12);
  EXPECT_NEAR(r.debias, debias / b.batch, 1e-12);
  EXPECT_DOUBLE_EQ(r.negative, negative / b.batch);
  EXPECT_DOUBLE_EQ(r.max_abs_q, max_abs_q);
  EXPECT_NEAR(r.loss, r.td - r.debias, 1e-12);
}

// The paper's shape computes the same bits as the defaulted arguments (no DescentShape).
TEST(DescentShape, PaperShapeIsBitIdenticalToTheDefault) {
  const auto q = random_vector<float>(2 * 64 * 4, 75, -5, 5);
  const auto xi = random_vector<float>(64 * 4, 76, -5, 5);
  const auto reward = random_vector<float>(64, 77);
  std::vector<float> mask(64, 1.0f);
  std::vector<std::int32_t> action(64);
  for (int i = 0; i < 64; ++i) action[i] = i % 4;
  std::vector<float> g1(q.size()), g2(q.size());
  const auto a = cpu::descent_batch<float>(64, 4, 0.99f, 0.1f, q.data(), xi.data(), action.data(),
                                           reward.data(), mask.data(), g1.data());
  const auto b = cpu::descent_batch<float>(64, 4, 0.99f, 0.1f, q.data(), xi.data(), action.data(),
                                           reward.data(), mask.data(), g2.data(),
                                           DescentShape{1.0f, 0.0f, 0, 0});
  EXPECT_EQ(a.loss, b.loss);
  EXPECT_EQ(g1, g2);
  // And the gradients are the paper's formula's: -2 delta and 2 gamma m (delta - gamma e) pi.
  std::vector<float> pi(4);
  for (int i = 0; i < 64; ++i) {
    const float v = soft_policy(q.data() + (64 + i) * 4, 4, 0.1f, pi.data());
    const float delta = reward[i] + 0.99f * v - q[i * 4 + action[i]];
    const float e = v - xi[i * 4 + action[i]];
    EXPECT_NEAR(g1[i * 4 + action[i]], -2 * delta / 64, 1e-6f);
    for (int j = 0; j < 4; ++j) {
      EXPECT_NEAR(g1[(64 + i) * 4 + j], 2 * 0.99f * (delta - 0.99f * e) * pi[j] / 64, 1e-6f);
    }
  }
}

// Through the Q network: the parameter gradient of a non-default shape against central
// differences on every parameter.
TEST(DescentShape, NetworkParameterGradientsMatchCentralDifferences) {
  const MlpLayout layout(MlpSpec{4, {8, 6}, 3});
  Batch b = random_batch(79);
  const int rows = b.batch, d = 4;
  const double gamma = 0.95, lambda = 0.7;
  const DescentShape shape{0.3f, 0.4f, 1, 0};
  const auto obs_pair = random_vector<double>(2 * rows * d, 80);
  auto q_params = random_vector<double>(layout.stride(), 81, -0.6, 0.6);
  const auto xi_params = random_vector<double>(layout.stride(), 82, -0.6, 0.6);
  std::vector<double> q_hidden(2 * rows * layout.hidden_total()), q_out(2 * rows * b.actions);
  std::vector<double> xi_hidden(rows * layout.hidden_total()), xi_out(rows * b.actions);
  std::vector<double> grad_out(2 * rows * b.actions);
  auto descent = [&] {
    cpu::mlp_forward_reference<double>(layout, 2 * rows, q_params.data(), obs_pair.data(),
                                       q_hidden.data(), q_out.data());
    cpu::mlp_forward_reference<double>(layout, rows, xi_params.data(), obs_pair.data(),
                                       xi_hidden.data(), xi_out.data());
    return cpu::descent_batch<double>(rows, b.actions, gamma, lambda, q_out.data(), xi_out.data(),
                                      b.action.data(), b.reward.data(), b.mask.data(),
                                      grad_out.data(), shape)
        .loss;
  };
  descent();
  std::vector<double> grad_q(layout.stride());
  cpu::mlp_backward_reference<double>(layout, 2 * rows, q_params.data(), obs_pair.data(),
                                      q_hidden.data(), grad_out.data(), grad_q.data(), nullptr);
  for (std::size_t k = 0; k < layout.stride(); ++k) {
    const double fd = central_difference(descent, q_params[k], 1e-7);
    ASSERT_LT(relative_error(grad_q[k], fd, 1e-4), 2e-5) << "Q parameter " << k;
  }
}

TEST(AdamOptions, ClippingAndWeightDecayMatchAFloat64Implementation) {
  auto backend = make_cpu_backend(2);
  constexpr int kReplicas = 3;
  constexpr std::size_t kStride = 40;
  const auto init = random_vector<float>(kReplicas * kStride, 91);
  auto params = backend->allocate_array<float>(kReplicas * kStride);
  auto grads = backend->allocate_array<float>(kReplicas * kStride);
  auto m = backend->allocate_array<float>(kReplicas * kStride);
  auto v = backend->allocate_array<float>(kReplicas * kStride);
  auto step = backend->allocate_array<std::int64_t>(1);
  auto clock = backend->allocate_array<std::int64_t>(1);
  auto sizes = backend->allocate_array<StepSize>(kReplicas);
  StepSize host_sizes[kReplicas] = {};
  host_sizes[0].c1 = 1e-2f;                                     // plain
  host_sizes[1].c1 = 1e-2f, host_sizes[1].grad_clip = 0.3f;     // clipped
  host_sizes[2].c1 = 5e-2f, host_sizes[2].weight_decay = 0.1f;  // decayed
  backend->copy_to_device(sizes.data(), host_sizes, sizeof(host_sizes));
  backend->copy_to_device(params.data(), init.data(), init.size() * sizeof(float));

  std::vector<double> p(init.begin(), init.end()), mm(init.size(), 0), vv(init.size(), 0);
  int clipped = 0;
  for (int t = 1; t <= 20; ++t) {
    const auto g = random_vector<float>(init.size(), 200 + t);
    backend->copy_to_device(grads.data(), g.data(), g.size() * sizeof(float));
    backend->adam_step(AdamArgs{kReplicas, kStride, params.data(), grads.data(), m.data(), v.data(),
                                sizes.data(), AdamConfig{}, step.data(), clock.data()});
    for (std::size_t i = 0; i < p.size(); ++i) {
      const StepSize& s = host_sizes[i / kStride];
      double gi = g[i];
      if (s.grad_clip > 0 && std::abs(gi) > s.grad_clip) {
        gi = gi > 0 ? s.grad_clip : -s.grad_clip;
        ++clipped;
      }
      p[i] *= 1 - double(s.c1) * s.weight_decay;
      mm[i] = 0.9 * mm[i] + 0.1 * gi;
      vv[i] = 0.999 * vv[i] + 0.001 * gi * gi;
      const double mh = mm[i] / (1 - std::pow(0.9, t)), vh = vv[i] / (1 - std::pow(0.999, t));
      p[i] -= s.c1 * mh / (std::sqrt(vh) + 1e-8);
    }
  }
  EXPECT_GT(clipped, 100);  // the clip is active on a good share of the updates
  for (std::size_t i = 0; i < p.size(); ++i) {
    ASSERT_NEAR(params.data()[i], p[i], 2e-5 * (1 + std::abs(p[i]))) << "parameter " << i;
  }
}

TEST(AdamOptions, ZeroOptionsKeepThePlainUpdateBits) {
  const auto g = random_vector<float>(256, 93, -3, 3);
  for (std::size_t i = 0; i < g.size(); ++i) {
    float p1 = 0.3f, m1 = 0.01f, v1 = 0.02f, p2 = p1, m2 = m1, v2 = v1;
    adam_update<float>(p1, m1, v1, g[i], 1e-3f, 0.9f, 0.999f, 1e-8f, 0.19f, 0.002f);
    adam_update<float>(p2, m2, v2, g[i], 1e-3f, 0.9f, 0.999f, 1e-8f, 0.19f, 0.002f, 0.0f, 0.0f);
    ASSERT_EQ(p1, p2);
    ASSERT_EQ(m1, m2);
    ASSERT_EQ(v1, v2);
  }
}

TEST(LrDecay, StepSizeIsLrOverOnePlusKt) {
  OffGladiusConfig config;
  ReplicaConfig replica;
  replica.lr_decay = 1e-3f;
  const StepSize s = replica_step_size(config, replica, 3e-4f);
  for (long long t : {0LL, 1LL, 10LL, 999LL, 100000LL}) {
    // The update after t completed iterations runs on schedule clock t + 1.
    const double expected = 3e-4 / (1 + 1e-3 * double(t));
    EXPECT_NEAR(scheduled_step_size(s.c1, s.c2, s.inverse_time, t + 1), expected, 1e-6 * expected)
        << "t = " << t;
  }
  replica.lr_decay = 0;
  replica.grad_clip = 2.0f;
  replica.weight_decay = 0.01f;
  const StepSize plain = replica_step_size(config, replica, 3e-4f);
  EXPECT_EQ(plain.inverse_time, 0);
  EXPECT_EQ(plain.c1, 3e-4f);
  EXPECT_EQ(plain.grad_clip, 2.0f);
  EXPECT_EQ(plain.weight_decay, 0.01f);
}

TEST(StabiliserConfig, ValidationNamesTheFieldAndRange) {
  auto expect_invalid = [](auto edit, const char* field) {
    OffGladiusConfig c;
    edit(c.replicas.front());
    try {
      c.validate();
      ADD_FAILURE() << field << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expect_invalid([](ReplicaConfig& r) { r.debias_weight = 1.5f; }, "debias_weight");
  expect_invalid([](ReplicaConfig& r) { r.debias_weight = -0.1f; }, "debias_weight");
  expect_invalid([](ReplicaConfig& r) { r.huber = -1.0f; }, "huber");
  expect_invalid([](ReplicaConfig& r) { r.debias_cap = 1.5f; }, "debias_cap");
  expect_invalid([](ReplicaConfig& r) { r.debias_cap = -0.1f; }, "debias_cap");
  expect_invalid([](ReplicaConfig& r) { r.debias_cap = NAN; }, "debias_cap");
  expect_invalid([](ReplicaConfig& r) { r.grad_clip = NAN; }, "grad_clip");
  expect_invalid([](ReplicaConfig& r) { r.weight_decay = 1.0f; }, "weight_decay");
  expect_invalid([](ReplicaConfig& r) { r.lr_decay = 2.0f; }, "lr_decay");
  OffGladiusConfig c;
  c.schedule = StepSchedule::kInverseTime;
  c.replicas.front().lr_decay = 1e-5f;
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

TEST(Presets, EachPresetSetsWhatItSays) {
  const OffGladiusConfig paper = OffGladiusConfig::paper_defaults("Acrobot-v1");
  OffGladiusConfig c = paper;
  apply_off_gladius_preset(parse_off_gladius_preset("paper"), c);
  EXPECT_EQ(c.replicas, paper.replicas);
  EXPECT_EQ(c.gamma, paper.gamma);

  c = paper;
  c.replicas = {ReplicaConfig{7}, ReplicaConfig{8}};
  apply_off_gladius_preset(OffGladiusPreset::kStable, c);
  for (const ReplicaConfig& r : c.replicas) {
    EXPECT_TRUE(r.init_bias_from_data);
    EXPECT_EQ(r.debias_weight, 1.0f);  // Algorithm 1's loss, unchanged
  }
  EXPECT_EQ(c.replicas[1].seed, 8u);
  EXPECT_EQ(c.replicas[1].lr_q, ReplicaConfig{}.lr_q);  // Acrobot keeps its step
  EXPECT_EQ(c.replicas[1].lr_decay, 0.0f);
  EXPECT_EQ(c.replicas[1].support_filter, 0.0f);  // no environment named: no filter
  c.validate();

  OffGladiusConfig acrobot = paper;
  apply_off_gladius_preset(OffGladiusPreset::kStable, acrobot, "Acrobot-v1");
  EXPECT_EQ(acrobot.replicas.front().support_filter, 0.3f);
  OffGladiusConfig cartpole = OffGladiusConfig::paper_defaults("CartPole-v1");
  apply_off_gladius_preset(OffGladiusPreset::kStable, cartpole, "CartPole-v1");
  EXPECT_EQ(cartpole.replicas.front().support_filter, 0.0f);
  // CartPole keeps Algorithm 1 exactly: its Q drifts from 0 the right way.
  EXPECT_EQ(cartpole.replicas, OffGladiusConfig::paper_defaults("CartPole-v1").replicas);

  OffGladiusConfig lunar = OffGladiusConfig::paper_defaults("LunarLander-v3");
  apply_off_gladius_preset(OffGladiusPreset::kStable, lunar, "LunarLander-v3");
  EXPECT_TRUE(lunar.replicas.front().init_bias_from_data);
  EXPECT_EQ(lunar.replicas.front().lr_q, 1e-3f);
  EXPECT_EQ(lunar.replicas.front().lr_decay, 1e-4f);
  EXPECT_EQ(lunar.replicas.front().lr_xi, 3e-3f);  // the paper's
  EXPECT_EQ(lunar.replicas.front().support_filter, 0.3f);
  EXPECT_EQ(lunar.replicas.front().debias_weight, 1.0f);  // Algorithm 1's loss
  EXPECT_FALSE(lunar.replicas.front().average_q);
  EXPECT_EQ(lunar.iterations, OffGladiusConfig::paper_defaults("LunarLander-v3").iterations);
  lunar.validate();

  c = paper;
  apply_off_gladius_preset(OffGladiusPreset::kAuthors, c);
  EXPECT_EQ(c.gamma, 0.95f);
  EXPECT_EQ(c.batch, 512);
  EXPECT_EQ(c.xi_steps, 1);
  EXPECT_EQ(c.hidden, (std::vector<int>{128, 128, 128}));
  EXPECT_TRUE(c.replicas.front().abs_residual);
  EXPECT_EQ(c.replicas.front().lr_decay, 1e-5f);
  c.validate();

  EXPECT_EQ(preset_name(parse_off_gladius_preset("stable")), "stable");
  try {
    parse_off_gladius_preset("stabel");
    ADD_FAILURE() << "a misspelt preset was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("paper, stable or authors"), std::string::npos);
  }
}

TEST(InitBias, FromDataStartsQAndXiAtTheMeanRewardLevel) {
  const TabularMdp mdp = TabularMdp::random(4, 2, 5, 0.1, 0.0);
  const Dataset data = flatten_episodes(sample_tabular_episodes(mdp, 50, 6, 3), 4, 2);
  OffGladiusConfig config;
  config.hidden = {8};
  config.gamma = 0.9f;
  ReplicaConfig plain{3}, level = plain, fixed = plain;
  level.init_bias_from_data = true;
  fixed.init_bias = -7.5f;
  config.replicas = {plain, level, fixed};
  auto backend = make_cpu_backend(1);
  OffGladiusTrainer trainer(*backend, data, config);
  double mean = 0;
  for (float r : data.reward) mean += r;
  mean /= double(data.reward.size());
  const float expected = static_cast<float>(mean / (1.0 - double(0.9f)));
  EXPECT_FLOAT_EQ(mean_reward_level(data, 0.9f), expected);
  const LayerSlice& out = trainer.q_layout().layers().back();
  const ReplicaState s0 = trainer.state(0), s1 = trainer.state(1), s2 = trainer.state(2);
  for (std::size_t i = 0; i < s0.q_params.size(); ++i) {
    const bool output_bias = i >= out.bias_offset && i < out.bias_offset + out.out;
    if (output_bias) {
      EXPECT_EQ(s0.q_params[i], 0.0f);
      EXPECT_EQ(s1.q_params[i], expected);
      EXPECT_EQ(s1.xi_params[i], expected);
      EXPECT_EQ(s2.q_params[i], -7.5f);
    } else {
      // Everything else is the same seed's orthogonal initialisation.
      EXPECT_EQ(s1.q_params[i], s0.q_params[i]) << i;
      EXPECT_EQ(s2.xi_params[i], s0.xi_params[i]) << i;
    }
  }
}

// Replicas with different stabilisers advance in the same launches without touching each
// other: training them together equals training each alone, bit for bit.
TEST(StabiliserReplicas, TrainTogetherAsTheyTrainAlone) {
  const TabularMdp mdp = TabularMdp::random(5, 3, 11, 0.1, 0.0);
  const Dataset data = flatten_episodes(sample_tabular_episodes(mdp, 200, 8, 3), 5, 3);
  OffGladiusConfig config;
  config.hidden = {16};
  config.batch = 64;
  config.xi_steps = 2;
  ReplicaConfig a{1, 1e-2f, 3e-2f, 0.5f};
  ReplicaConfig b = a;
  b.seed = 2;
  b.debias_weight = 0.0f;
  b.huber = 0.5f;
  b.abs_residual = true;
  b.grad_clip = 0.05f;
  b.weight_decay = 1e-2f;
  b.lr_decay = 1e-2f;
  b.init_bias_from_data = true;
  ReplicaConfig c = a;  // the cap acts on the correction, which b drops
  c.seed = 3;
  c.debias_cap = 0.5f;
  auto backend = make_cpu_backend(1);
  config.replicas = {a, b, c};
  OffGladiusTrainer both(*backend, data, config);
  both.train(30);
  const TrainingMetrics mb = both.read_metrics();
  for (int r = 0; r < 3; ++r) {
    OffGladiusConfig one = config;
    one.replicas = {config.replicas[r]};
    OffGladiusTrainer alone(*backend, data, one);
    alone.train(30);
    const TrainingMetrics ma = alone.read_metrics();
    EXPECT_EQ(alone.state(0).q_params, both.state(r).q_params) << "replica " << r;
    EXPECT_EQ(alone.state(0).xi_adam_v, both.state(r).xi_adam_v) << "replica " << r;
    EXPECT_EQ(ma.descent_loss[0], mb.descent_loss[r]);
    EXPECT_EQ(ma.td_term[0], mb.td_term[r]);
  }
  // The options changed what replicas b and c learnt (c differs from a in the cap alone, once
  // its seed is a's).
  EXPECT_NE(both.state(0).q_params, both.state(1).q_params);
  OffGladiusConfig a_with_cap = config;
  a_with_cap.replicas = {a};
  a_with_cap.replicas.front().debias_cap = 0.5f;
  OffGladiusTrainer capped(*backend, data, a_with_cap);
  capped.train(30);
  EXPECT_NE(capped.state(0).q_params, both.state(0).q_params);
}

}  // namespace
}  // namespace gladius
