// The baselines' backend ops on CUDA against the CPU backend: the discrete-CQL, behaviour-cloning
// and OptiDICE losses, the device-to-device copy (eagerly and captured in a repeat() graph),
// add_to, and a few training iterations of each trainer end to end (graph replay and CQL target
// updates included).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/cql_trainer.hpp"
#include "gladius/optidice_trainer.hpp"
#include "gladius/tabular_mdp.hpp"
#include "tests/gpu/gpu_test_support.hpp"

namespace gladius {
namespace {

using gpu_test::download;
using gpu_test::relative_error;
using gpu_test::upload;

struct CqlInputs {
  int replicas, batch, actions;
  std::vector<float> q, q_next, q_target, reward, mask, metrics;
  std::vector<std::int32_t> action;
};

CqlInputs random_cql(int replicas, int batch, int actions, std::mt19937_64& rng) {
  CqlInputs in{replicas, batch, actions, {}, {}, {}, {}, {}, {}, {}};
  const std::size_t n = std::size_t(replicas) * batch * actions,
                    rows = std::size_t(replicas) * batch;
  in.q = gpu_test::random_floats(n, rng, -5.0f, 5.0f);
  in.q_next = gpu_test::random_floats(n, rng, -5.0f, 5.0f);
  in.q_target = gpu_test::random_floats(n, rng, -5.0f, 5.0f);
  in.reward = gpu_test::random_floats(rows, rng, -1.0f, 1.0f);
  const gpu_test::RandomTransitions drawn = gpu_test::random_transitions(rows, actions, rng);
  in.mask = drawn.mask;
  in.action = drawn.action;
  in.metrics = gpu_test::random_metrics(replicas, rng);
  return in;
}

struct CqlResult {
  std::vector<float> grad, metrics;
};

CqlResult run_cql(Backend& backend, const CqlInputs& in, float alpha) {
  auto q = upload(backend, in.q);
  auto q_next = upload(backend, in.q_next);
  auto q_target = upload(backend, in.q_target);
  auto action = upload(backend, in.action);
  auto reward = upload(backend, in.reward);
  auto mask = upload(backend, in.mask);
  auto metrics = upload(backend, in.metrics);
  auto grad = gpu_test::poisoned(backend, in.q.size());
  CqlArgs args;
  args.replicas = in.replicas;
  args.batch = in.batch;
  args.actions = in.actions;
  args.gamma = 0.99f;
  args.alpha = alpha;
  args.q = q.data();
  args.q_next = q_next.data();
  args.q_target_next = q_target.data();
  args.action = action.data();
  args.reward = reward.data();
  args.mask = mask.data();
  args.grad_q = grad.data();
  args.metrics = metrics.data();
  backend.cql_loss(args);
  return {download(backend, grad), download(backend, metrics)};
}

class CudaBaselines : public gpu_test::CudaVsCpu<> {};

TEST_F(CudaBaselines, CqlLossMatchesCpu) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  struct Shape {
    int replicas, batch, actions;
    float alpha;
  };
  for (const Shape& s : {Shape{1, 1, 1, 1.0f}, Shape{3, 1024, 2, 5.0f}, Shape{2, 257, 3, 1.0f},
                         Shape{4, 1000, 64, 0.5f}, Shape{1, 4096, 4, 0.0f}}) {
    SCOPED_TRACE("R " + std::to_string(s.replicas) + " B " + std::to_string(s.batch) + " A " +
                 std::to_string(s.actions));
    const CqlInputs in = random_cql(s.replicas, s.batch, s.actions, rng);
    const CqlResult gpu = run_cql(*cuda_, in, s.alpha);
    const CqlResult cpu = run_cql(*cpu_, in, s.alpha);
    EXPECT_LE(relative_error(gpu.grad, cpu.grad), 1e-5) << "grad_q";
    EXPECT_LE(relative_error(gpu.metrics, cpu.metrics), 1e-5) << "metrics";
  }
}

struct BehaviorCloningResult {
  std::vector<float> grad, loss_sum;
};

// Two calls, so loss_sum's accumulation is compared too; logits uniform in [-magnitude,
// magnitude], loss_sum starting at random values.
BehaviorCloningResult run_behavior_cloning(Backend& backend, int replicas, int batch, int actions,
                                           const std::vector<float>& logits_host,
                                           const std::vector<std::int32_t>& action_host,
                                           const std::vector<float>& loss_sum_host) {
  auto logits = upload(backend, logits_host);
  auto action = upload(backend, action_host);
  auto loss_sum = upload(backend, loss_sum_host);
  auto grad = gpu_test::poisoned(backend, logits_host.size());
  BehaviorCloningArgs args;
  args.replicas = replicas;
  args.batch = batch;
  args.actions = actions;
  args.logits = logits.data();
  args.action = action.data();
  args.grad_logits = grad.data();
  args.loss_sum = loss_sum.data();
  backend.behavior_cloning_loss(args);
  backend.behavior_cloning_loss(args);
  return {download(backend, grad), download(backend, loss_sum)};
}

TEST_F(CudaBaselines, BehaviorCloningLossMatchesCpu) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  struct Shape {
    int replicas, batch, actions;
    float magnitude;
  };
  for (const Shape& s :
       {Shape{1, 1, 1, 5.0f}, Shape{3, 1024, 2, 5.0f}, Shape{2, 257, 3, 5.0f},
        Shape{4, 1000, 64, 5.0f}, Shape{1, 4096, 4, 5.0f}, Shape{3, 333, 18, 80.0f}}) {
    SCOPED_TRACE("R " + std::to_string(s.replicas) + " B " + std::to_string(s.batch) + " A " +
                 std::to_string(s.actions) + " |logits| <= " + std::to_string(s.magnitude));
    const std::size_t rows = std::size_t(s.replicas) * s.batch;
    const std::vector<float> logits =
        gpu_test::random_floats(rows * s.actions, rng, -s.magnitude, s.magnitude);
    const std::vector<std::int32_t> action =
        gpu_test::random_transitions(rows, s.actions, rng).action;
    const std::vector<float> loss_sum = gpu_test::random_floats(s.replicas, rng, 0.0f, 10.0f);
    const BehaviorCloningResult gpu =
        run_behavior_cloning(*cuda_, s.replicas, s.batch, s.actions, logits, action, loss_sum);
    const BehaviorCloningResult cpu =
        run_behavior_cloning(*cpu_, s.replicas, s.batch, s.actions, logits, action, loss_sum);
    EXPECT_LE(relative_error(gpu.grad, cpu.grad), 1e-5) << "grad_logits";
    EXPECT_LE(relative_error(gpu.loss_sum, cpu.loss_sum), 1e-5) << "loss_sum";
    // The block reduction's order depends on the batch size alone: a rerun gives the same bits.
    const BehaviorCloningResult again =
        run_behavior_cloning(*cuda_, s.replicas, s.batch, s.actions, logits, action, loss_sum);
    EXPECT_TRUE(gpu_test::bit_equal(again.loss_sum, gpu.loss_sum)) << "loss_sum is deterministic";
    EXPECT_TRUE(gpu_test::bit_equal(again.grad, gpu.grad)) << "grad_logits is deterministic";
  }
}

TEST_F(CudaBaselines, CopyDeviceWorksEagerlyAndInsideAGraph) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  const std::vector<float> a = gpu_test::random_floats(1000, rng),
                           b = gpu_test::random_floats(1000, rng);
  auto src = upload(*cuda_, a);
  auto dst = gpu_test::poisoned(*cuda_, a.size());
  cuda_->copy_device(dst.data(), src.data(), a.size() * sizeof(float));
  EXPECT_EQ(download(*cuda_, dst), a);
  // Captured: the graph copies whatever src holds when it replays.
  auto dst2 = gpu_test::poisoned(*cuda_, a.size());
  auto body = [&] { cuda_->copy_device(dst2.data(), src.data(), a.size() * sizeof(float)); };
  cuda_->repeat("copy-device-test", body, 2);
  EXPECT_EQ(download(*cuda_, dst2), a);
  cuda_->copy_to_device(src.data(), b.data(), b.size() * sizeof(float));
  cuda_->repeat("copy-device-test", body, 1);
  EXPECT_EQ(download(*cuda_, dst2), b);
}

TEST_F(CudaBaselines, CqlTrainingMatchesCpu) {
  const TabularMdp mdp = TabularMdp::random(6, 3, 2024, 0.1, 0.0);
  const Dataset data = flatten_episodes(sample_tabular_episodes(mdp, 200, 8, 7), 6, 3);
  CqlConfig config;
  config.common.hidden = {32, 32};
  config.common.batch = 256;
  config.common.replicas = {ReplicaConfig{1, 1e-3f, 1e-3f, 1.0f},
                            ReplicaConfig{2, 3e-4f, 1e-3f, 1.0f}};
  config.alpha = 1.0f;
  config.target_update_every = 7;  // several target updates between graph chunks
  CqlTrainer gpu(*cuda_, data, config), cpu(*cpu_, data, config);
  gpu.train(10);
  cpu.train(10);
  gpu.train(15);
  cpu.train(15);
  const TrainingMetrics mg = gpu.read_metrics(), mc = cpu.read_metrics();
  for (int r = 0; r < 2; ++r) {
    SCOPED_TRACE("replica " + std::to_string(r));
    const ReplicaState sg = gpu.state(r), sc = cpu.state(r);
    EXPECT_LE(relative_error(sg.q_params, sc.q_params), 1e-3) << "Q";
    EXPECT_LE(relative_error(sg.xi_params, sc.xi_params), 1e-3) << "target";
    EXPECT_NEAR(mg.descent_loss[r], mc.descent_loss[r], 1e-3 * (1 + std::abs(mc.descent_loss[r])));
    EXPECT_NEAR(mg.ascent_loss[r], mc.ascent_loss[r], 1e-3 * (1 + std::abs(mc.ascent_loss[r])));
  }
}

struct DiceInputs {
  int replicas, batch, actions;
  std::vector<float> nu, nu_init, e, logits, reward, mask, metrics;
  std::vector<std::int32_t> action;
};

DiceInputs random_dice(int replicas, int batch, int actions, std::mt19937_64& rng) {
  DiceInputs in{replicas, batch, actions, {}, {}, {}, {}, {}, {}, {}, {}};
  const std::size_t rows = std::size_t(replicas) * batch, n = rows * actions;
  in.nu = gpu_test::random_floats(2 * rows, rng, -3.0f, 3.0f);
  in.nu_init = gpu_test::random_floats(rows, rng, -3.0f, 3.0f);
  in.e = gpu_test::random_floats(n, rng, -3.0f, 3.0f);
  in.logits = gpu_test::random_floats(n, rng, -5.0f, 5.0f);
  in.reward = gpu_test::random_floats(rows, rng, -1.0f, 1.0f);
  const gpu_test::RandomTransitions drawn = gpu_test::random_transitions(rows, actions, rng);
  in.mask = drawn.mask;
  in.action = drawn.action;
  in.metrics = gpu_test::random_metrics(replicas, rng);
  return in;
}

struct DiceResult {
  std::vector<float> grad_nu, grad_nu_init, grad_e, grad_logits, metrics;
};

DiceResult run_dice(Backend& backend, const DiceInputs& in, float alpha) {
  auto nu = upload(backend, in.nu);
  auto nu_init = upload(backend, in.nu_init);
  auto e = upload(backend, in.e);
  auto logits = upload(backend, in.logits);
  auto action = upload(backend, in.action);
  auto reward = upload(backend, in.reward);
  auto mask = upload(backend, in.mask);
  auto metrics = upload(backend, in.metrics);
  auto grad_nu = gpu_test::poisoned(backend, in.nu.size());
  auto grad_nu_init = gpu_test::poisoned(backend, in.nu_init.size());
  auto grad_e = gpu_test::poisoned(backend, in.e.size());
  auto grad_logits = gpu_test::poisoned(backend, in.logits.size());
  OptiDiceArgs args;
  args.replicas = in.replicas;
  args.batch = in.batch;
  args.actions = in.actions;
  args.gamma = 0.99f;
  args.alpha = alpha;
  args.nu = nu.data();
  args.nu_init = nu_init.data();
  args.e = e.data();
  args.logits = logits.data();
  args.action = action.data();
  args.reward = reward.data();
  args.mask = mask.data();
  args.grad_nu = grad_nu.data();
  args.grad_nu_init = grad_nu_init.data();
  args.grad_e = grad_e.data();
  args.grad_logits = grad_logits.data();
  args.metrics = metrics.data();
  backend.optidice_loss(args);
  return {download(backend, grad_nu), download(backend, grad_nu_init), download(backend, grad_e),
          download(backend, grad_logits), download(backend, metrics)};
}

TEST_F(CudaBaselines, OptiDiceLossMatchesCpu) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  struct Shape {
    int replicas, batch, actions;
    float alpha;
  };
  for (const Shape& s : {Shape{1, 1, 1, 1.0f}, Shape{3, 1024, 2, 1.0f}, Shape{2, 257, 3, 0.1f},
                         Shape{4, 1000, 64, 2.0f}}) {
    SCOPED_TRACE("R " + std::to_string(s.replicas) + " B " + std::to_string(s.batch) + " A " +
                 std::to_string(s.actions));
    const DiceInputs in = random_dice(s.replicas, s.batch, s.actions, rng);
    const DiceResult gpu = run_dice(*cuda_, in, s.alpha);
    const DiceResult cpu = run_dice(*cpu_, in, s.alpha);
    EXPECT_LE(relative_error(gpu.grad_nu, cpu.grad_nu), 1e-5) << "grad_nu";
    EXPECT_LE(relative_error(gpu.grad_nu_init, cpu.grad_nu_init), 1e-5) << "grad_nu_init";
    EXPECT_LE(relative_error(gpu.grad_e, cpu.grad_e), 1e-5) << "grad_e";
    EXPECT_LE(relative_error(gpu.grad_logits, cpu.grad_logits), 1e-5) << "grad_logits";
    EXPECT_LE(relative_error(gpu.metrics, cpu.metrics), 1e-5) << "metrics";
  }
}

TEST_F(CudaBaselines, AddToMatchesCpu) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  for (std::size_t n : {std::size_t(1), std::size_t(1000), std::size_t(3) << 20}) {
    const std::vector<float> a = gpu_test::random_floats(n, rng),
                             b = gpu_test::random_floats(n, rng);
    std::vector<float> expected(n);
    for (std::size_t i = 0; i < n; ++i) expected[i] = a[i] + b[i];
    auto dst = upload(*cuda_, a);
    auto src = upload(*cuda_, b);
    cuda_->add_to(dst.data(), src.data(), n);
    EXPECT_EQ(download(*cuda_, dst), expected) << n << " floats";
  }
}

TEST_F(CudaBaselines, OptiDiceTrainingMatchesCpu) {
  const TabularMdp mdp = TabularMdp::random(6, 3, 2024, 0.1, 0.0);
  const Dataset data = flatten_episodes(sample_tabular_episodes(mdp, 200, 8, 7), 6, 3);
  OptiDiceConfig config;
  config.common.hidden = {32, 32};
  config.common.batch = 256;
  config.common.replicas = {ReplicaConfig{1, 1e-3f, 1e-3f, 1.0f},
                            ReplicaConfig{2, 3e-4f, 3e-3f, 1.0f}};
  OptiDiceTrainer gpu(*cuda_, data, config), cpu(*cpu_, data, config);
  gpu.train(10);
  cpu.train(10);
  gpu.train(15);
  cpu.train(15);
  const TrainingMetrics mg = gpu.read_metrics(), mc = cpu.read_metrics();
  for (int r = 0; r < 2; ++r) {
    SCOPED_TRACE("replica " + std::to_string(r));
    const ReplicaState sg = gpu.state(r), sc = cpu.state(r);
    EXPECT_LE(relative_error(sg.q_params, sc.q_params), 1e-3) << "policy";
    EXPECT_LE(relative_error(sg.xi_params, sc.xi_params), 1e-3) << "nu";
    EXPECT_NEAR(mg.descent_loss[r], mc.descent_loss[r], 1e-3 * (1 + std::abs(mc.descent_loss[r])));
    EXPECT_NEAR(mg.ascent_loss[r], mc.ascent_loss[r], 1e-3 * (1 + std::abs(mc.ascent_loss[r])));
  }
}

}  // namespace
}  // namespace gladius
