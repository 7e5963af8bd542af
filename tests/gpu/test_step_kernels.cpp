// The soft-Bellman descent/ascent, Adam, sampler and counter kernels of the CUDA backend
// against the CPU backend on fresh random inputs, and their independence of the replica
// count.
#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <vector>

#include "gladius/backend.hpp"
#include "tests/gpu/gpu_test_support.hpp"

namespace gladius {
namespace {

using gpu_test::bit_equal;
using gpu_test::download;
using gpu_test::relative_error;
using gpu_test::upload;

struct BellmanInputs {
  int replicas, batch, actions;
  std::vector<float> lambda, q, xi, reward, mask, metrics;
  std::vector<std::int32_t> action;
};

BellmanInputs random_bellman(int replicas, int batch, int actions, std::mt19937_64& rng) {
  BellmanInputs in{replicas, batch, actions, {}, {}, {}, {}, {}, {}, {}};
  const std::size_t R = replicas, B = batch, A = actions;
  in.lambda = gpu_test::replica_lambdas(replicas);
  in.q = gpu_test::random_floats(R * 2 * B * A, rng, -5.0f, 5.0f);
  in.xi = gpu_test::random_floats(R * B * A, rng, -5.0f, 5.0f);
  in.reward = gpu_test::random_floats(R * B, rng, -1.0f, 1.0f);
  const gpu_test::RandomTransitions drawn = gpu_test::random_transitions(R * B, actions, rng);
  in.mask = drawn.mask;
  in.action = drawn.action;
  in.metrics = gpu_test::random_metrics(replicas, rng);  // accumulated into
  return in;
}

struct BellmanResult {
  std::vector<float> grad, metrics;
};

// `shapes`: one DescentShape per replica, or empty for the paper's loss (a null shape array).
BellmanResult run_descent(Backend& backend, const BellmanInputs& in, float gamma,
                          const std::vector<DescentShape>& shapes = {}) {
  auto lambda = upload(backend, in.lambda);
  DeviceArray<DescentShape> shape;
  if (!shapes.empty()) shape = upload(backend, shapes);
  auto q = upload(backend, in.q);
  auto xi = upload(backend, in.xi);
  auto action = upload(backend, in.action);
  auto reward = upload(backend, in.reward);
  auto mask = upload(backend, in.mask);
  auto metrics = upload(backend, in.metrics);
  auto grad = gpu_test::poisoned(backend, in.q.size());
  DescentArgs args;
  args.replicas = in.replicas;
  args.batch = in.batch;
  args.actions = in.actions;
  args.gamma = gamma;
  args.lambda = lambda.data();
  args.shape = shapes.empty() ? nullptr : shape.data();
  args.q = q.data();
  args.xi = xi.data();
  args.action = action.data();
  args.reward = reward.data();
  args.mask = mask.data();
  args.grad_q = grad.data();
  args.metrics = metrics.data();
  backend.soft_bellman_descent(args);
  return {download(backend, grad), download(backend, metrics)};
}

BellmanResult run_ascent(Backend& backend, const BellmanInputs& in) {
  auto lambda = upload(backend, in.lambda);
  // Q(s') of the ascent: the second half of each replica's q block, here simply the first
  // R x B x A floats of q.
  auto q_next = upload(backend, gpu_test::slice(in.q, 0, in.xi.size()));
  auto xi = upload(backend, in.xi);
  auto action = upload(backend, in.action);
  auto mask = upload(backend, in.mask);
  auto metrics = upload(backend, in.metrics);
  auto grad = gpu_test::poisoned(backend, in.xi.size());
  AscentArgs args;
  args.replicas = in.replicas;
  args.batch = in.batch;
  args.actions = in.actions;
  args.lambda = lambda.data();
  args.q_next = q_next.data();
  args.xi = xi.data();
  args.action = action.data();
  args.mask = mask.data();
  args.grad_xi = grad.data();
  args.metrics = metrics.data();
  backend.soft_bellman_ascent(args);
  return {download(backend, grad), download(backend, metrics)};
}

BellmanInputs replica_of(const BellmanInputs& in, int r) {
  const std::size_t B = in.batch, A = in.actions;
  BellmanInputs one{
      1,
      in.batch,
      in.actions,
      {in.lambda[r]},
      gpu_test::slice(in.q, r * 2 * B * A, 2 * B * A),
      gpu_test::slice(in.xi, r * B * A, B * A),
      gpu_test::slice(in.reward, r * B, B),
      gpu_test::slice(in.mask, r * B, B),
      gpu_test::slice(in.metrics, r * kNumMetrics, kNumMetrics),
      std::vector<std::int32_t>(in.action.begin() + r * B, in.action.begin() + (r + 1) * B)};
  return one;
}

class CudaStepKernels : public gpu_test::CudaVsCpu<> {};

TEST_F(CudaStepKernels, SoftBellmanMatchesCpu) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  struct Shape {
    int replicas, batch, actions;
  };
  for (const Shape s : {Shape{1, 1024, 4}, Shape{5, 1024, 2}, Shape{5, 1000, 3}, Shape{3, 77, 64},
                        Shape{2, 1, 1}, Shape{5, 4099, 7}}) {
    SCOPED_TRACE("R=" + std::to_string(s.replicas) + " B=" + std::to_string(s.batch) +
                 " A=" + std::to_string(s.actions));
    const BellmanInputs in = random_bellman(s.replicas, s.batch, s.actions, rng);
    const BellmanResult gpu_d = run_descent(*cuda_, in, 0.99f);
    const BellmanResult cpu_d = run_descent(*cpu_, in, 0.99f);
    EXPECT_LE(relative_error(gpu_d.grad, cpu_d.grad), 1e-5) << "descent grad_q";
    EXPECT_LE(relative_error(gpu_d.metrics, cpu_d.metrics), 1e-5) << "descent metrics";
    const BellmanResult gpu_a = run_ascent(*cuda_, in);
    const BellmanResult cpu_a = run_ascent(*cpu_, in);
    EXPECT_LE(relative_error(gpu_a.grad, cpu_a.grad), 1e-5) << "ascent grad_xi";
    EXPECT_LE(relative_error(gpu_a.metrics, cpu_a.metrics), 1e-5) << "ascent metrics";
    for (int r = 0; r < s.replicas; ++r) {
      const std::size_t m = r * kNumMetrics;
      EXPECT_EQ(gpu_d.metrics[m + kDescentSteps], in.metrics[m + kDescentSteps] + 1.0f);
      EXPECT_EQ(gpu_a.metrics[m + kAscentSteps], in.metrics[m + kAscentSteps] + 1.0f);
      EXPECT_NEAR(gpu_d.metrics[m + kDescentLossSum] - in.metrics[m + kDescentLossSum],
                  cpu_d.metrics[m + kDescentLossSum] - in.metrics[m + kDescentLossSum],
                  1e-4 * std::abs(cpu_d.metrics[m + kDescentLossSum]) + 1e-5);
    }
  }
}

TEST_F(CudaStepKernels, SoftBellmanIsDeterministicAndReplicaIndependent) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  const BellmanInputs in = random_bellman(5, 1024, 4, rng);
  const BellmanResult d1 = run_descent(*cuda_, in, 0.99f), d2 = run_descent(*cuda_, in, 0.99f);
  EXPECT_TRUE(bit_equal(d1.grad, d2.grad));
  EXPECT_TRUE(bit_equal(d1.metrics, d2.metrics));
  const BellmanResult a_all = run_ascent(*cuda_, in);
  for (int r : {0, 3}) {
    const BellmanInputs one = replica_of(in, r);
    const BellmanResult d = run_descent(*cuda_, one, 0.99f);
    const std::size_t block = 2 * std::size_t(in.batch) * in.actions;
    EXPECT_TRUE(bit_equal(d.grad, gpu_test::slice(d1.grad, r * block, block)));
    EXPECT_TRUE(bit_equal(d.metrics, gpu_test::slice(d1.metrics, r * kNumMetrics, kNumMetrics)));
    // The one-replica ascent reads Q(s') from the first B x A floats of that replica's q.
    BellmanInputs one_ascent = one;
    one_ascent.q = gpu_test::slice(in.q, r * std::size_t(in.batch) * in.actions,
                                   std::size_t(in.batch) * in.actions);
    const BellmanResult a = run_ascent(*cuda_, one_ascent);
    const std::size_t xblock = std::size_t(in.batch) * in.actions;
    EXPECT_TRUE(bit_equal(a.grad, gpu_test::slice(a_all.grad, r * xblock, xblock)));
    EXPECT_TRUE(bit_equal(a.metrics, gpu_test::slice(a_all.metrics, r * kNumMetrics, kNumMetrics)));
  }
}

// Every stabiliser shape of the descent loss, one per replica, against the CPU; each replica's
// result is the same bits alone as among the others, and the paper's shape as a null array.
TEST_F(CudaStepKernels, DescentShapesMatchCpuAndStayPerReplica) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  const std::vector<DescentShape> shapes = {
      {1.0f, 0.0f, 0, 0},  {0.0f, 0.0f, 0, 0},    {0.5f, 1.5f, 0, 0},    {1.0f, 0.0f, 1, 0},
      {0.25f, 0.8f, 1, 0}, {1.0f, 0.0f, 0, 0.5f}, {0.75f, 1.5f, 1, 1.0f}};
  const int R = static_cast<int>(shapes.size());
  for (const int batch : {1024, 77}) {
    const BellmanInputs in = random_bellman(R, batch, 4, rng);
    const BellmanResult gpu = run_descent(*cuda_, in, 0.97f, shapes);
    const BellmanResult cpu = run_descent(*cpu_, in, 0.97f, shapes);
    EXPECT_LE(relative_error(gpu.grad, cpu.grad), 1e-5) << "descent grad_q, B " << batch;
    EXPECT_LE(relative_error(gpu.metrics, cpu.metrics), 1e-5) << "descent metrics, B " << batch;
    for (int r = 0; r < R; ++r) {
      const std::size_t m = r * kNumMetrics;
      // The diagnostics are filled in: the TD term grows, the max |Q| is at least what came in.
      EXPECT_GT(gpu.metrics[m + kTdTermSum], in.metrics[m + kTdTermSum]);
      EXPECT_GE(gpu.metrics[m + kMaxAbsQ], in.metrics[m + kMaxAbsQ]);
      const BellmanResult alone = run_descent(*cuda_, replica_of(in, r), 0.97f, {shapes[r]});
      const std::size_t block = 2 * std::size_t(batch) * in.actions;
      EXPECT_TRUE(bit_equal(alone.grad, gpu_test::slice(gpu.grad, r * block, block))) << r;
      EXPECT_TRUE(bit_equal(alone.metrics, gpu_test::slice(gpu.metrics, m, kNumMetrics))) << r;
    }
    const BellmanResult null_shape = run_descent(*cuda_, replica_of(in, 0), 0.97f);
    const BellmanResult paper = run_descent(*cuda_, replica_of(in, 0), 0.97f, {shapes[0]});
    EXPECT_TRUE(bit_equal(null_shape.grad, paper.grad));
  }
}

struct AdamState {
  std::vector<float> params, m, v;
  std::int64_t step;
};

AdamState run_adam(Backend& backend, int replicas, std::size_t stride, const AdamState& start,
                   const std::vector<float>& grads, const std::vector<StepSize>& sizes) {
  auto params = upload(backend, start.params);
  auto m = upload(backend, start.m);
  auto v = upload(backend, start.v);
  auto g = upload(backend, grads);
  auto step_size = upload(backend, sizes);
  auto step = upload(backend, std::vector<std::int64_t>{start.step});
  auto clock = upload(backend, std::vector<std::int64_t>{start.step * 3});
  AdamArgs args;
  args.replicas = replicas;
  args.stride = stride;
  args.params = params.data();
  args.grads = g.data();
  args.m = m.data();
  args.v = v.data();
  args.step_size = step_size.data();
  args.step = step.data();
  args.schedule_clock = clock.data();
  backend.adam_step(args);
  backend.adam_step(args);  // twice: the second must see t advanced on the device
  return {download(backend, params), download(backend, m), download(backend, v),
          download(backend, step)[0]};
}

TEST_F(CudaStepKernels, AdamMatchesCpu) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  for (const std::size_t stride : {std::size_t(17952), std::size_t(32), std::size_t(1003)}) {
    const int R = 5;
    SCOPED_TRACE("stride " + std::to_string(stride));
    const std::size_t n = R * stride;
    AdamState start{gpu_test::random_floats(n, rng), gpu_test::random_floats(n, rng, -0.1f, 0.1f),
                    gpu_test::random_floats(n, rng, 0.0f, 0.01f), 6};
    const std::vector<float> grads = gpu_test::random_floats(n, rng, -0.5f, 0.5f);
    std::vector<StepSize> sizes(R);
    sizes[1].c1 = 3e-3f;
    sizes[2].inverse_time = 1;
    sizes[2].c1 = 0.5f;
    sizes[2].c2 = 1000.0f;
    sizes[4].c1 = 1e-2f;
    const AdamState gpu = run_adam(*cuda_, R, stride, start, grads, sizes);
    const AdamState cpu = run_adam(*cpu_, R, stride, start, grads, sizes);
    EXPECT_EQ(gpu.step, 8);
    EXPECT_EQ(cpu.step, 8);
    EXPECT_LE(relative_error(gpu.params, cpu.params), 1e-5);
    EXPECT_LE(relative_error(gpu.m, cpu.m), 1e-5);
    EXPECT_LE(relative_error(gpu.v, cpu.v), 1e-5);
    // Replica 2 alone gives the same bits as replica 2 among five.
    AdamState one{gpu_test::slice(start.params, 2 * stride, stride),
                  gpu_test::slice(start.m, 2 * stride, stride),
                  gpu_test::slice(start.v, 2 * stride, stride), 6};
    const AdamState alone =
        run_adam(*cuda_, 1, stride, one, gpu_test::slice(grads, 2 * stride, stride), {sizes[2]});
    EXPECT_TRUE(bit_equal(alone.params, gpu_test::slice(gpu.params, 2 * stride, stride)));
  }
}

// Gradient clipping and decoupled weight decay, per replica, against the CPU.
TEST_F(CudaStepKernels, AdamOptionsMatchCpu) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  for (const std::size_t stride : {std::size_t(17952), std::size_t(1003)}) {
    const int R = 4;
    const std::size_t n = R * stride;
    AdamState start{gpu_test::random_floats(n, rng), gpu_test::random_floats(n, rng, -0.1f, 0.1f),
                    gpu_test::random_floats(n, rng, 0.0f, 0.01f), 6};
    const std::vector<float> grads = gpu_test::random_floats(n, rng, -0.5f, 0.5f);
    std::vector<StepSize> sizes(R);
    sizes[1].grad_clip = 0.1f;
    sizes[2].weight_decay = 0.05f;
    sizes[2].c1 = 1e-2f;
    sizes[3].grad_clip = 0.2f;
    sizes[3].weight_decay = 1e-3f;
    sizes[3].inverse_time = 1;
    sizes[3].c1 = 10.0f;
    sizes[3].c2 = 99999.0f;
    const AdamState gpu = run_adam(*cuda_, R, stride, start, grads, sizes);
    const AdamState cpu = run_adam(*cpu_, R, stride, start, grads, sizes);
    EXPECT_LE(relative_error(gpu.params, cpu.params), 1e-5) << "stride " << stride;
    EXPECT_LE(relative_error(gpu.m, cpu.m), 1e-5) << "stride " << stride;
    EXPECT_LE(relative_error(gpu.v, cpu.v), 1e-5) << "stride " << stride;
    // The options change the result (so the comparison above is not of two plain updates).
    std::vector<StepSize> plain(R);
    plain[2].c1 = 1e-2f;
    const AdamState unclipped = run_adam(*cuda_, R, stride, start, grads, plain);
    EXPECT_FALSE(bit_equal(gpu_test::slice(unclipped.m, stride, stride),
                           gpu_test::slice(gpu.m, stride, stride)));
    EXPECT_FALSE(bit_equal(gpu_test::slice(unclipped.params, 2 * stride, stride),
                           gpu_test::slice(gpu.params, 2 * stride, stride)));
  }
}

struct SampleResult {
  std::vector<float> obs_pair, reward, mask;
  std::vector<std::int32_t> action;
};

SampleResult run_sample(Backend& backend, int replicas, int batch, std::uint32_t stream,
                        int streams, std::int64_t iteration,
                        const std::vector<std::uint64_t>& seeds, const std::vector<float>& obs,
                        const std::vector<float>& next_obs, const std::vector<std::int32_t>& action,
                        const std::vector<float>& reward, const std::vector<float>& mask,
                        int obs_dim) {
  auto d_obs = upload(backend, obs);
  auto d_next = upload(backend, next_obs);
  auto d_action = upload(backend, action);
  auto d_reward = upload(backend, reward);
  auto d_mask = upload(backend, mask);
  auto d_seeds = upload(backend, seeds);
  auto d_iteration = upload(backend, std::vector<std::int64_t>{iteration});
  const std::size_t rb = std::size_t(streams) * replicas * batch;
  auto obs_pair = gpu_test::poisoned(backend, rb * 2 * obs_dim);
  auto out_reward = gpu_test::poisoned(backend, rb);
  auto out_mask = gpu_test::poisoned(backend, rb);
  auto out_action = upload(backend, std::vector<std::int32_t>(rb, -1));
  DatasetView view;
  view.size = std::int64_t(action.size());
  view.obs_dim = obs_dim;
  view.obs = d_obs.data();
  view.next_obs = d_next.data();
  view.action = d_action.data();
  view.reward = d_reward.data();
  view.mask = d_mask.data();
  SampleArgs args{replicas,       batch,           d_seeds.data(),    d_iteration.data(),
                  stream,         obs_pair.data(), out_action.data(), out_reward.data(),
                  out_mask.data()};
  args.streams = streams;
  backend.sample_transitions(view, args);
  return {download(backend, obs_pair), download(backend, out_reward), download(backend, out_mask),
          download(backend, out_action)};
}

TEST_F(CudaStepKernels, SamplerMatchesCpuExactly) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  std::mt19937_64 rng(seed_);
  const int n = 10007, d = 8, R = 5;
  const std::vector<float> obs = gpu_test::random_floats(std::size_t(n) * d, rng);
  const std::vector<float> next_obs = gpu_test::random_floats(std::size_t(n) * d, rng);
  const std::vector<float> reward = gpu_test::random_floats(n, rng);
  std::vector<float> mask(n);
  std::vector<std::int32_t> action(n);
  for (int i = 0; i < n; ++i) {
    mask[i] = float(i % 3 != 0);
    action[i] = i % 4;
  }
  std::vector<std::uint64_t> seeds;
  for (int r = 0; r < R; ++r) seeds.push_back(rng());
  for (const int streams : {1, 3}) {
    for (const int batch : {1024, 1000, 1}) {
      SCOPED_TRACE("batch " + std::to_string(batch) + ", streams " + std::to_string(streams));
      const std::int64_t iteration = std::int64_t(rng() % (1ull << 40));
      const SampleResult gpu = run_sample(*cuda_, R, batch, 3, streams, iteration, seeds, obs,
                                          next_obs, action, reward, mask, d);
      const SampleResult cpu = run_sample(*cpu_, R, batch, 3, streams, iteration, seeds, obs,
                                          next_obs, action, reward, mask, d);
      EXPECT_TRUE(bit_equal(gpu.obs_pair, cpu.obs_pair));
      EXPECT_TRUE(bit_equal(gpu.reward, cpu.reward));
      EXPECT_TRUE(bit_equal(gpu.mask, cpu.mask));
      EXPECT_EQ(gpu.action, cpu.action);
    }
  }
}

TEST_F(CudaStepKernels, IncrementAdvancesTheCounterOnTheDevice) {
  auto counter = upload(*cuda_, std::vector<std::int64_t>{41});
  for (int i = 0; i < 3; ++i) cuda_->increment(counter.data());
  EXPECT_EQ(download(*cuda_, counter)[0], 44);
}

}  // namespace
}  // namespace gladius
