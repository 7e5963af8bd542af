// CudaBackend behaviour beyond single kernels: repeat() graph replay equals eager launches,
// bad shapes are refused with std::invalid_argument, host work inside a captured body is
// refused, and the Off-GLADIUS trainer agrees with the CPU backend.
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>

#include <memory>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/dataset.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/soft_bellman.hpp"
#include "tests/gpu/gpu_test_support.hpp"

namespace gladius {
namespace {

using gpu_test::bit_equal;
using gpu_test::download;
using gpu_test::relative_error;
using gpu_test::upload;

Dataset random_dataset(int n, int obs_dim, int actions, std::mt19937_64& rng) {
  Dataset d;
  d.obs_dim = obs_dim;
  d.num_actions = actions;
  d.obs = gpu_test::random_floats(std::size_t(n) * obs_dim, rng);
  d.next_obs = gpu_test::random_floats(std::size_t(n) * obs_dim, rng);
  d.reward = gpu_test::random_floats(n, rng, -1.0f, 1.0f);
  std::uniform_int_distribution<int> pick(0, actions - 1);
  std::bernoulli_distribution end(0.05);
  for (int i = 0; i < n; ++i) {
    d.action.push_back(pick(rng));
    d.terminated.push_back(end(rng) ? 1 : 0);
    d.truncated.push_back(end(rng) ? 1 : 0);
  }
  return d;
}

OffGladiusConfig small_config() {
  OffGladiusConfig c;
  c.batch = 256;
  c.xi_steps = 3;
  c.hidden = {64, 64};
  c.iterations = 200;
  c.replicas = {ReplicaConfig{11, 3e-4f, 3e-3f, 1.0f}, ReplicaConfig{12, 3e-4f, 3e-4f, 0.1f},
                ReplicaConfig{13, 1e-3f, 3e-3f, 0.5f}};
  return c;
}

class CudaBackendTest : public ::testing::Test {
 protected:
  void SetUp() override {
    GLADIUS_REQUIRE_CUDA();
    cuda_ = make_cuda_backend(0);
    seed_ = gpu_test::fresh_seed();
  }
  std::unique_ptr<Backend> cuda_;
  std::uint64_t seed_ = 0;
};

TEST_F(CudaBackendTest, RepeatReplayEqualsEagerLaunches) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  const Dataset data = random_dataset(5000, 4, 2, rng);
  const OffGladiusConfig config = small_config();
  OffGladiusTrainer graphed(*cuda_, data, config);
  OffGladiusTrainer eager(*cuda_, data, config);
  graphed.train(40);                            // one eager run, one capture, 39 replays
  graphed.train(10);                            // 10 replays of the cached graph
  for (int i = 0; i < 50; ++i) eager.train(1);  // times = 1: always eager, never captured
  for (int r = 0; r < graphed.replicas(); ++r) {
    const ReplicaState a = graphed.state(r), b = eager.state(r);
    EXPECT_TRUE(bit_equal(a.q_params, b.q_params)) << "replica " << r;
    EXPECT_TRUE(bit_equal(a.xi_params, b.xi_params)) << "replica " << r;
    EXPECT_TRUE(bit_equal(a.q_adam_v, b.q_adam_v)) << "replica " << r;
    EXPECT_TRUE(gpu_test::all_finite(a.q_params));
  }
  const TrainingMetrics ma = graphed.read_metrics(), mb = eager.read_metrics();
  EXPECT_EQ(ma.descent_loss, mb.descent_loss);
  EXPECT_EQ(ma.ascent_loss, mb.ascent_loss);
}

TEST_F(CudaBackendTest, TrainerAgreesWithCpuBackend) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  const Dataset data = random_dataset(5000, 4, 2, rng);
  const OffGladiusConfig config = small_config();
  auto cpu = make_cpu_backend();
  OffGladiusTrainer on_gpu(*cuda_, data, config);
  OffGladiusTrainer on_cpu(*cpu, data, config);
  // Same initial parameters on both (orthogonal init runs on the host).
  for (int r = 0; r < on_gpu.replicas(); ++r)
    ASSERT_TRUE(bit_equal(on_gpu.state(r).q_params, on_cpu.state(r).q_params));
  // A few iterations: both backends compute the same function, so the parameters agree to
  // float rounding.
  on_gpu.train(5);
  on_cpu.train(5);
  for (int r = 0; r < on_gpu.replicas(); ++r) {
    SCOPED_TRACE("replica " + std::to_string(r) + " after 5 iterations");
    EXPECT_LE(relative_error(on_gpu.state(r).q_params, on_cpu.state(r).q_params), 1e-5);
    EXPECT_LE(relative_error(on_gpu.state(r).xi_params, on_cpu.state(r).xi_params), 1e-5);
  }
  on_gpu.read_metrics();
  on_cpu.read_metrics();
  // A few hundred iterations on identical batches: the losses still agree to 1e-2. Training
  // amplifies the two backends' different rounding of the same sums: one seed of 2026-12-12
  // (11390365483028224147) ended 0.47% apart in one replica's ascent loss, most end within
  // 0.1%. The raw parameters drift further apart: Adam divides each coordinate's step by its
  // gradient's RMS, so coordinates whose gradient is ~0 take lr-sized steps steered by rounding
  // noise (lr up to 3e-3 here) without changing the networks' outputs on the data.
  on_gpu.train(config.iterations - 5);
  on_cpu.train(config.iterations - 5);
  const TrainingMetrics mg = on_gpu.read_metrics(), mc = on_cpu.read_metrics();
  for (int r = 0; r < on_gpu.replicas(); ++r) {
    SCOPED_TRACE("replica " + std::to_string(r));
    EXPECT_LE(relative_error(on_gpu.state(r).q_params, on_cpu.state(r).q_params), 2e-2);
    EXPECT_LE(relative_error(on_gpu.state(r).xi_params, on_cpu.state(r).xi_params), 2e-1);
    EXPECT_NEAR(mg.descent_loss[r], mc.descent_loss[r], 1e-2 * std::abs(mc.descent_loss[r]) + 1e-5);
    EXPECT_NEAR(mg.ascent_loss[r], mc.ascent_loss[r], 1e-2 * std::abs(mc.ascent_loss[r]) + 1e-5);
    EXPECT_NEAR(mg.mean_q[r], mc.mean_q[r], 1e-2 * std::abs(mc.mean_q[r]) + 1e-5);
  }
}

// Replicas with every stabiliser (docs/DESIGN.md section 12) train on the GPU as on the CPU, and
// the loss diagnostics agree.
TEST_F(CudaBackendTest, StabilisedTrainerAgreesWithCpuBackend) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  const Dataset data = random_dataset(5000, 4, 3, rng);
  OffGladiusConfig config = small_config();
  config.replicas[0].debias_weight = 0.0f;
  config.replicas[0].grad_clip = 0.5f;
  config.replicas[0].lr_decay = 1e-3f;
  config.replicas[1].huber = 0.3f;
  config.replicas[1].abs_residual = true;
  config.replicas[1].weight_decay = 1e-2f;
  config.replicas[2].debias_weight = 0.5f;
  config.replicas[2].abs_residual = true;
  // The correction capped at 0.4 of the TD term; with the paper's loss otherwise.
  config.replicas.push_back(ReplicaConfig{14, 3e-4f, 3e-3f, 1.0f});
  config.replicas[3].debias_cap = 0.4f;
  config.replicas.push_back(ReplicaConfig{15, 1e-3f, 3e-3f, 0.5f});
  config.replicas[4].debias_cap = 1.0f;
  config.replicas[4].huber = 0.3f;
  auto cpu = make_cpu_backend();
  OffGladiusTrainer on_gpu(*cuda_, data, config);
  OffGladiusTrainer on_cpu(*cpu, data, config);
  on_gpu.train(5);
  on_cpu.train(5);
  for (int r = 0; r < on_gpu.replicas(); ++r) {
    SCOPED_TRACE("replica " + std::to_string(r) + " after 5 iterations");
    EXPECT_LE(relative_error(on_gpu.state(r).q_params, on_cpu.state(r).q_params), 1e-5);
    EXPECT_LE(relative_error(on_gpu.state(r).xi_params, on_cpu.state(r).xi_params), 1e-5);
  }
  const TrainingMetrics mg = on_gpu.read_metrics(), mc = on_cpu.read_metrics();
  for (int r = 0; r < on_gpu.replicas(); ++r) {
    SCOPED_TRACE("replica " + std::to_string(r));
    EXPECT_NEAR(mg.descent_loss[r], mc.descent_loss[r], 1e-4 * std::abs(mc.descent_loss[r]) + 1e-6);
    EXPECT_NEAR(mg.td_term[r], mc.td_term[r], 1e-4 * std::abs(mc.td_term[r]) + 1e-6);
    EXPECT_NEAR(mg.debias_term[r], mc.debias_term[r], 1e-4 * std::abs(mc.debias_term[r]) + 1e-6);
    EXPECT_NEAR(mg.negative_rows[r], mc.negative_rows[r], 1e-3);
    EXPECT_NEAR(mg.max_abs_q[r], mc.max_abs_q[r], 1e-4 * mc.max_abs_q[r]);
    EXPECT_GT(mg.td_term[r], 0.0);
  }
  const std::vector<float> probe = gpu_test::random_floats(64 * 4, rng);
  const ProbeDiagnostics pg = on_gpu.probe(probe, 64).value(), pc = on_cpu.probe(probe, 64).value();
  for (int r = 0; r < on_gpu.replicas(); ++r) {
    EXPECT_NEAR(pg.q_grad_norm[r], pc.q_grad_norm[r], 1e-3 * pc.q_grad_norm[r]);
    EXPECT_NEAR(pg.xi_grad_norm[r], pc.xi_grad_norm[r], 1e-3 * pc.xi_grad_norm[r]);
    EXPECT_EQ(pg.greedy_share[r].size(), 3u);
  }
}

// Iterate averaging (docs/DESIGN.md section 12.5) inside the captured iteration: the running sum
// and the acting average agree with the CPU backend's, across closed windows and a window still
// open, and a replica that does not average acts with its Q.
TEST_F(CudaBackendTest, IterateAverageAgreesWithCpuBackend) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  const Dataset data = random_dataset(5000, 4, 3, rng);
  OffGladiusConfig config = small_config();
  config.average_window = 3;
  config.replicas[1].average_q = true;
  config.replicas[2].average_q = true;
  auto cpu = make_cpu_backend();
  OffGladiusTrainer on_gpu(*cuda_, data, config);
  OffGladiusTrainer on_cpu(*cpu, data, config);
  // Chunks of 3, 1, 2 and 2 iterations through the captured graph; windows close at 3 and 6, and
  // the sum holds iterations 7 and 8 at the end.
  on_gpu.train(4);
  on_gpu.train(4);
  on_cpu.train(8);
  auto params = [](const Trainer& t, Backend& backend, const char* name) {
    const Network& n = t.network(name);
    return download(backend, n.params.data(), n.total());
  };
  for (const char* name : {"q_average", "q_sum", "q"}) {
    SCOPED_TRACE(name);
    EXPECT_LE(relative_error(params(on_gpu, *cuda_, name), params(on_cpu, *cpu, name)), 1e-5);
  }
  const Network& q = on_gpu.network("q");
  const std::vector<float> acting = params(on_gpu, *cuda_, "q_average"),
                           last = params(on_gpu, *cuda_, "q");
  const std::size_t stride = q.stride();
  EXPECT_TRUE(std::equal(acting.begin(), acting.begin() + stride, last.begin()));
  EXPECT_FALSE(
      std::equal(acting.begin() + stride, acting.begin() + 2 * stride, last.begin() + stride));
}

// The return-to-go warm start (docs/DESIGN.md section 12.7) inside the captured iteration: its
// own graph for the warm-start iterations, then the Bellman descent's, switching inside one
// train() call, as on the CPU backend.
TEST_F(CudaBackendTest, McWarmStartAgreesWithCpuBackend) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  Dataset data = random_dataset(5000, 4, 3, rng);
  // Episodes whose rows join (s' is the next row's s), so that the return-to-go sums rewards.
  for (std::size_t i = 0; i + 1 < 5000; ++i) {
    if (data.terminated[i] || data.truncated[i]) continue;
    std::copy_n(data.obs.begin() + (i + 1) * 4, 4, data.next_obs.begin() + i * 4);
  }
  OffGladiusConfig config = small_config();
  config.mc_warm_start = 5;
  auto cpu = make_cpu_backend();
  OffGladiusTrainer on_gpu(*cuda_, data, config);
  OffGladiusTrainer on_cpu(*cpu, data, config);
  on_gpu.train(3);
  on_gpu.train(4);  // 2 warm-start iterations, then 2 of the Bellman descent
  on_cpu.train(7);
  auto params = [](const Trainer& t, Backend& backend, const char* name) {
    const Network& n = t.network(name);
    return download(backend, n.params.data(), n.total());
  };
  for (const char* name : {"q", "xi"}) {
    SCOPED_TRACE(name);
    EXPECT_LE(relative_error(params(on_gpu, *cuda_, name), params(on_cpu, *cpu, name)), 1e-5);
  }
  const TrainingMetrics mg = on_gpu.read_metrics(), mc = on_cpu.read_metrics();
  for (int r = 0; r < on_gpu.replicas(); ++r) {
    EXPECT_NEAR(mg.descent_loss[r], mc.descent_loss[r], 1e-4 * std::abs(mc.descent_loss[r]) + 1e-6);
  }
  OffGladiusConfig plain = config;
  plain.mc_warm_start = 0;
  OffGladiusTrainer cold(*cuda_, data, plain);
  cold.train(7);
  EXPECT_NE(params(cold, *cuda_, "q"), params(on_gpu, *cuda_, "q"));
}

// The behaviour filter (docs/DESIGN.md section 12.6) inside the captured iteration: the behaviour
// network trains as on the CPU backend, Q and xi are unchanged by it, and a filtered greedy
// policy on the GPU acts as the CPU's does.
TEST_F(CudaBackendTest, BehaviourFilterAgreesWithCpuBackend) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  const Dataset data = random_dataset(5000, 4, 3, rng);
  OffGladiusConfig config = small_config();
  config.replicas[1].support_filter = 0.5f;
  auto cpu = make_cpu_backend();
  OffGladiusTrainer on_gpu(*cuda_, data, config);
  OffGladiusTrainer on_cpu(*cpu, data, config);
  on_gpu.train(3);
  on_gpu.train(5);
  on_cpu.train(8);
  auto params = [](const Trainer& t, Backend& backend, const char* name) {
    const Network& n = t.network(name);
    return download(backend, n.params.data(), n.total());
  };
  for (const char* name : {"behavior", "q", "xi"}) {
    SCOPED_TRACE(name);
    EXPECT_LE(relative_error(params(on_gpu, *cuda_, name), params(on_cpu, *cpu, name)), 1e-5);
  }
  OffGladiusConfig plain = config;
  plain.replicas[1].support_filter = 0.0f;
  OffGladiusTrainer unfiltered(*cuda_, data, plain);
  unfiltered.train(8);
  EXPECT_EQ(params(unfiltered, *cuda_, "q"), params(on_gpu, *cuda_, "q"));

  const std::optional<ProbeDiagnostics> pg = on_gpu.probe(std::vector<float>(4 * 16, 0.5f), 16),
                                        pc = on_cpu.probe(std::vector<float>(4 * 16, 0.5f), 16);
  ASSERT_TRUE(pg && pc);
  ASSERT_EQ(pg->behavior_loss.size(), config.replicas.size());
  for (std::size_t r = 0; r < pc->behavior_loss.size(); ++r) {
    EXPECT_NEAR(pg->behavior_loss[r], pc->behavior_loss[r], 1e-4 * pc->behavior_loss[r]);
  }
}

TEST_F(CudaBackendTest, RepeatRefusesHostWorkInsideTheBodyAndRecovers) {
  auto counter = upload(*cuda_, std::vector<std::int64_t>{0});
  std::int64_t host = 0;
  auto body = [&] {
    cuda_->increment(counter.data());
    cuda_->copy_to_host(&host, counter.data(), sizeof(host));
  };
  // The eager first run is legal; the capture of the second is not.
  EXPECT_THROW(cuda_->repeat("host-read", body, 3), std::logic_error);
  cuda_->repeat(
      "count", [&] { cuda_->increment(counter.data()); }, 5);
  EXPECT_EQ(download(*cuda_, counter)[0], 1 + 5);
}

TEST_F(CudaBackendTest, BadShapesAreRefused) {
  const MlpLayout layout(MlpSpec{8, {128, 128}, 4});
  const MlpLayout wide(MlpSpec{8, {300}, 4});
  auto params = cuda_->allocate_array<float>(layout.stride());
  auto wide_params = cuda_->allocate_array<float>(wide.stride());
  auto buf = cuda_->allocate_array<float>(1 << 16);
  float* p = params.data();
  float* x = buf.data();
  EXPECT_THROW(cuda_->mlp_forward(layout, 1, 0, p, x, 0, x, x), std::invalid_argument);
  EXPECT_THROW(cuda_->mlp_forward(layout, 0, 8, p, x, 0, x, x), std::invalid_argument);
  EXPECT_THROW(cuda_->mlp_forward(layout, 1, 8, nullptr, x, 0, x, x), std::invalid_argument);
  EXPECT_THROW(cuda_->mlp_forward(layout, 1, 8, p, x, 0, nullptr, x), std::invalid_argument);
  EXPECT_THROW(cuda_->mlp_forward(wide, 1, 8, wide_params.data(), x, 0, x, x),
               std::invalid_argument);
  EXPECT_THROW(cuda_->mlp_backward(layout, 1, -3, p, x, 0, x, x, x, nullptr),
               std::invalid_argument);
  EXPECT_THROW(cuda_->mlp_backward(layout, 1, 8, p, x, 0, x, nullptr, x, nullptr),
               std::invalid_argument);
  try {
    cuda_->mlp_forward(wide, 1, 8, wide_params.data(), x, 0, x, x);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("hidden[0]"), std::string::npos) << e.what();
  }
  // Layer norm runs on the CPU backend only: the kernels refuse its layout, naming it, and the
  // trainer refuses it before allocating.
  const MlpLayout normed(MlpSpec{8, {128, 128}, 4, true});
  auto normed_params = cuda_->allocate_array<float>(normed.stride());
  try {
    cuda_->mlp_forward(normed, 1, 8, normed_params.data(), x, 0, x, x);
    ADD_FAILURE() << "a layer-norm layout ran on CUDA";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("layer norm"), std::string::npos) << e.what();
  }
  OffGladiusConfig normed_config = small_config();
  normed_config.layer_norm = true;
  std::mt19937_64 rng(seed_);
  const Dataset data = random_dataset(500, 8, 4, rng);
  EXPECT_THROW({ OffGladiusTrainer refused(*cuda_, data, normed_config); }, std::invalid_argument);

  auto lambda = upload(*cuda_, std::vector<float>{1.0f});
  auto action = cuda_->allocate_array<std::int32_t>(1024);
  DescentArgs d;
  d.replicas = 1;
  d.batch = 16;
  d.actions = kMaxActions + 1;
  d.lambda = lambda.data();
  d.q = d.xi = d.reward = d.mask = x;
  d.grad_q = d.metrics = x;
  d.action = action.data();
  EXPECT_THROW(cuda_->soft_bellman_descent(d), std::invalid_argument);
  d.actions = 4;
  d.batch = 0;
  EXPECT_THROW(cuda_->soft_bellman_descent(d), std::invalid_argument);
  d.batch = 16;
  d.grad_q = nullptr;
  EXPECT_THROW(cuda_->soft_bellman_descent(d), std::invalid_argument);

  AscentArgs a;
  a.replicas = 1;
  a.batch = 16;
  a.actions = 0;
  a.lambda = lambda.data();
  a.q_next = a.xi = a.mask = x;
  a.grad_xi = a.metrics = x;
  a.action = action.data();
  EXPECT_THROW(cuda_->soft_bellman_ascent(a), std::invalid_argument);

  AdamArgs adam;
  adam.replicas = 1;
  adam.stride = 32;
  adam.params = adam.m = adam.v = x;
  adam.grads = x;
  EXPECT_THROW(cuda_->adam_step(adam), std::invalid_argument);  // null step_size, step

  DatasetView view;
  SampleArgs s;
  s.replicas = 1;
  s.batch = 4;
  EXPECT_THROW(cuda_->sample_transitions(view, s), std::invalid_argument);  // empty dataset
  EXPECT_THROW(cuda_->increment(nullptr), std::invalid_argument);
  cuda_->synchronize();  // nothing bad was enqueued
}

// Both backends refuse through the argument structs' validate() (docs/DESIGN.md section 2.2):
// the same message for the same bad argument.
TEST_F(CudaBackendTest, RefusesWithTheCpuBackendsMessages) {
  auto cpu = make_cpu_backend();
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  DescentArgs d;
  d.replicas = 1;
  d.batch = 16;
  d.actions = 4;  // every pointer null: the first checked is named
  const std::string descent = message([&] { cuda_->soft_bellman_descent(d); });
  EXPECT_EQ(descent, "soft_bellman_descent: lambda must not be null");
  EXPECT_EQ(descent, message([&] { cpu->soft_bellman_descent(d); }));
  CqlArgs c;
  c.replicas = 1;
  c.batch = 0;
  c.actions = 2;
  EXPECT_EQ(message([&] { cuda_->cql_loss(c); }), message([&] { cpu->cql_loss(c); }));
  BehaviorCloningArgs bc;
  bc.replicas = 1;
  bc.batch = 8;
  bc.actions = 3;  // every pointer null: the first checked is named
  const std::string cloning = message([&] { cuda_->behavior_cloning_loss(bc); });
  EXPECT_EQ(cloning, "behavior_cloning_loss: logits must not be null");
  EXPECT_EQ(cloning, message([&] { cpu->behavior_cloning_loss(bc); }));
  DatasetView view;
  SampleArgs s;
  s.replicas = 1;
  s.batch = 4;
  EXPECT_EQ(message([&] { cuda_->sample_transitions(view, s); }),
            message([&] { cpu->sample_transitions(view, s); }));
  cuda_->synchronize();
}

}  // namespace
}  // namespace gladius
