// Backend::ascent_gradient, the xi step's forward + ascent loss + backward, which the CUDA
// backend fuses (kernels/ascent_gradient.cu): against the CPU backend on fresh random inputs,
// bit for bit against the CUDA backend's own unfused operations, and its refusals. And the
// trainer's whole xi update, ascent_gradient then adam_step: against the CPU backend, and run
// twice bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <ostream>
#include <random>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/mlp.hpp"
#include "tests/gpu/gpu_test_support.hpp"

namespace gladius {
namespace {

using gpu_test::bit_equal;
using gpu_test::download;
using gpu_test::relative_error;
using gpu_test::upload;

struct AscentCase {
  int input_dim;
  std::vector<int> hidden;
  int actions;
  int batch;
  int replicas;
  int q_next_blocks;  // q_next replica stride in batch x actions blocks (the xi_steps)
};

void PrintTo(const AscentCase& c, std::ostream* os) {
  *os << MlpSpec{c.input_dim, c.hidden, c.actions}.describe() << " B=" << c.batch
      << " R=" << c.replicas << " q_next_blocks=" << c.q_next_blocks;
}

struct AscentInputs {
  std::vector<float> params, input, q_next, lambda, mask, metrics;
  std::vector<std::int32_t> action;
  std::size_t input_stride = 0, q_next_stride = 0;
};

struct AscentResult {
  std::vector<float> hidden, xi, grad_xi, grad_params, metrics;  // metrics: what was added
};

AscentInputs random_inputs(const MlpLayout& layout, const AscentCase& c, std::mt19937_64& rng) {
  const std::size_t R = c.replicas, B = c.batch, A = c.actions;
  AscentInputs in;
  in.params = gpu_test::random_params(layout, c.replicas, rng);
  in.input_stride = B * c.input_dim + 8;  // a padded replica stride
  in.input = gpu_test::random_floats(in.input_stride * R, rng, -2.0f, 2.0f);
  in.q_next_stride = std::size_t(c.q_next_blocks) * B * A;
  in.q_next = gpu_test::random_floats(in.q_next_stride * R, rng, -5.0f, 5.0f);
  in.lambda = gpu_test::replica_lambdas(c.replicas);
  const gpu_test::RandomTransitions drawn = gpu_test::random_transitions(R * B, c.actions, rng);
  in.mask = drawn.mask;
  in.action = drawn.action;
  in.metrics = gpu_test::random_metrics(c.replicas, rng);  // accumulated into
  return in;
}

// An ascent case's inputs on a backend, and its outputs (hidden, xi, grad_xi, grad_params), which
// start as NaN.
struct AscentBuffers {
  DeviceArray<float> params, input, q_next, lambda, mask, metrics, hidden, xi, grad_xi, grad_params;
  DeviceArray<std::int32_t> action;
  AscentArgs loss;

  AscentBuffers(Backend& backend, const MlpLayout& layout, const AscentCase& c,
                const AscentInputs& in)
      : params(upload(backend, in.params)),
        input(upload(backend, in.input)),
        q_next(upload(backend, in.q_next)),
        lambda(upload(backend, in.lambda)),
        mask(upload(backend, in.mask)),
        metrics(upload(backend, in.metrics)),
        hidden(gpu_test::poisoned(
            backend,
            std::max<std::size_t>(1, std::size_t(c.replicas) * c.batch * layout.hidden_total()))),
        xi(gpu_test::poisoned(backend, std::size_t(c.replicas) * c.batch * c.actions)),
        grad_xi(gpu_test::poisoned(backend, std::size_t(c.replicas) * c.batch * c.actions)),
        grad_params(gpu_test::poisoned(backend, std::size_t(c.replicas) * layout.stride())),
        action(upload(backend, in.action)) {
    loss.replicas = c.replicas;
    loss.batch = c.batch;
    loss.actions = c.actions;
    loss.lambda = lambda.data();
    loss.q_next = q_next.data();
    loss.q_next_replica_stride = in.q_next_stride;
    loss.xi = xi.data();
    loss.action = action.data();
    loss.mask = mask.data();
    loss.grad_xi = grad_xi.data();
    loss.metrics = metrics.data();
  }
};

// One ascent_gradient on `backend` (fused = false: the Backend's unfused composition, on the
// same backend).
AscentResult run_ascent_gradient(Backend& backend, const MlpLayout& layout, const AscentCase& c,
                                 const AscentInputs& in, bool fused = true) {
  AscentBuffers d(backend, layout, c, in);
  if (fused) {
    backend.ascent_gradient(layout, d.params.data(), d.input.data(), in.input_stride,
                            d.hidden.data(), d.xi.data(), d.loss, d.grad_params.data());
  } else {
    backend.Backend::ascent_gradient(layout, d.params.data(), d.input.data(), in.input_stride,
                                     d.hidden.data(), d.xi.data(), d.loss, d.grad_params.data());
  }
  AscentResult out{download(backend, d.hidden), download(backend, d.xi),
                   download(backend, d.grad_xi), download(backend, d.grad_params),
                   download(backend, d.metrics)};
  // What the step added to the metrics (the loss sum and the step count).
  for (std::size_t i = 0; i < out.metrics.size(); ++i) out.metrics[i] -= in.metrics[i];
  if (layout.hidden_total() == 0) out.hidden.clear();  // the placeholder float is never written
  return out;
}

// The CPU backward of the xi network on the GPU's hidden cache and output gradient: the same
// ReLU masks on both sides (tests/gpu/test_mlp_kernels.cpp says why that matters).
std::vector<float> cpu_backward_on(Backend& cpu, const MlpLayout& layout, const AscentCase& c,
                                   const AscentInputs& in, const AscentResult& gpu) {
  auto params = upload(cpu, in.params);
  auto input = upload(cpu, in.input);
  auto hidden = upload(cpu, gpu.hidden.empty() ? std::vector<float>(1, 0.0f) : gpu.hidden);
  auto grad_xi = upload(cpu, gpu.grad_xi);
  auto grad_params = gpu_test::poisoned(cpu, std::size_t(c.replicas) * layout.stride());
  cpu.mlp_backward(layout, c.replicas, c.batch, params.data(), input.data(), in.input_stride,
                   hidden.data(), grad_xi.data(), grad_params.data(), nullptr);
  return download(cpu, grad_params);
}

class CudaAscentGradientTest : public gpu_test::CudaVsCpu<::testing::TestWithParam<AscentCase>> {
 protected:
  const AscentCase& c = GetParam();
  const MlpLayout layout{MlpSpec{c.input_dim, c.hidden, c.actions}};
  // Fresh random inputs of the case, from the test's seed.
  AscentInputs fresh_inputs() {
    std::mt19937_64 rng(seed_);
    return random_inputs(layout, c, rng);
  }
};

TEST_P(CudaAscentGradientTest, MatchesCpuBackend) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  const AscentInputs in = fresh_inputs();
  const AscentResult gpu = run_ascent_gradient(*cuda_, layout, c, in);
  const AscentResult cpu = run_ascent_gradient(*cpu_, layout, c, in);
  EXPECT_LE(relative_error(gpu.hidden, cpu.hidden), 1e-5);
  EXPECT_LE(relative_error(gpu.xi, cpu.xi), 1e-5);
  EXPECT_LE(relative_error(gpu.grad_xi, cpu.grad_xi), 1e-4);
  EXPECT_LE(relative_error(gpu.metrics, cpu.metrics), 1e-5);
  EXPECT_LE(relative_error(gpu.grad_params, cpu_backward_on(*cpu_, layout, c, in, gpu)), 1e-4);
  const std::vector<bool> pad = gpu_test::padding_mask(layout);
  for (int r = 0; r < c.replicas; ++r) {
    for (std::size_t j = 0; j < layout.stride(); ++j) {
      if (pad[j]) {
        ASSERT_EQ(gpu.grad_params[r * layout.stride() + j], 0.0f) << "padding " << j;
      }
    }
  }
}

TEST_P(CudaAscentGradientTest, FusedEqualsUnfusedBitForBit) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  const AscentInputs in = fresh_inputs();
  const AscentResult fused = run_ascent_gradient(*cuda_, layout, c, in, true);
  const AscentResult unfused = run_ascent_gradient(*cuda_, layout, c, in, false);
  EXPECT_TRUE(bit_equal(fused.hidden, unfused.hidden));
  EXPECT_TRUE(bit_equal(fused.xi, unfused.xi));
  EXPECT_TRUE(bit_equal(fused.grad_xi, unfused.grad_xi));
  EXPECT_TRUE(bit_equal(fused.grad_params, unfused.grad_params));
  // The loss metric is summed in another order (8-row groups, not one block reduction).
  EXPECT_LE(relative_error(fused.metrics, unfused.metrics), 1e-6);
}

struct UpdateResult {
  std::vector<float> params, m, v, grads, xi;
  std::vector<std::int64_t> counters;  // the xi step count, the schedule clock
};

// `steps` xi updates (ascent_gradient, then adam_step) on the same batch. Adam's step sizes differ
// per replica, and the schedule is the inverse-time one.
UpdateResult run_ascent_updates(Backend& backend, const MlpLayout& layout, const AscentCase& c,
                                const AscentInputs& in, int steps) {
  const std::size_t R = c.replicas;
  AscentBuffers d(backend, layout, c, in);
  auto m = upload(backend, std::vector<float>(R * layout.stride(), 0.0f));
  auto v = upload(backend, std::vector<float>(R * layout.stride(), 0.0f));
  std::vector<StepSize> sizes(R);
  for (std::size_t r = 0; r < R; ++r) sizes[r] = StepSize{1e-3f * float(r + 1), 5.0f, 1, 0};
  auto step_size = upload(backend, sizes);
  auto counters = upload(backend, std::vector<std::int64_t>{3, 7});
  const AdamArgs adam{c.replicas,      layout.stride(),    d.params.data(),  d.grad_params.data(),
                      m.data(),        v.data(),           step_size.data(), AdamConfig{},
                      counters.data(), counters.data() + 1};
  for (int step = 0; step < steps; ++step) {
    backend.ascent_gradient(layout, d.params.data(), d.input.data(), in.input_stride,
                            d.hidden.data(), d.xi.data(), d.loss, d.grad_params.data());
    backend.adam_step(adam);
  }
  return UpdateResult{download(backend, d.params), download(backend, m),
                      download(backend, v),        download(backend, d.grad_params),
                      download(backend, d.xi),     download(backend, counters)};
}

TEST_P(CudaAscentGradientTest, UpdatesRepeatBitForBit) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  const AscentInputs in = fresh_inputs();
  const UpdateResult first = run_ascent_updates(*cuda_, layout, c, in, 3);
  const UpdateResult second = run_ascent_updates(*cuda_, layout, c, in, 3);
  EXPECT_TRUE(bit_equal(first.params, second.params));
  EXPECT_TRUE(bit_equal(first.m, second.m));
  EXPECT_TRUE(bit_equal(first.v, second.v));
  EXPECT_TRUE(bit_equal(first.grads, second.grads));
  EXPECT_TRUE(bit_equal(first.xi, second.xi));
  EXPECT_EQ(first.counters, (std::vector<std::int64_t>{6, 7})) << "3 steps from 3; clock kept";
  EXPECT_EQ(second.counters, first.counters);
}

TEST_P(CudaAscentGradientTest, UpdateMatchesCpuBackend) {
  SCOPED_TRACE("seed " + std::to_string(seed_));
  const AscentInputs in = fresh_inputs();
  // One step: later steps would compare Adam's amplification of rounding, not the kernels.
  const UpdateResult gpu = run_ascent_updates(*cuda_, layout, c, in, 1);
  const UpdateResult cpu = run_ascent_updates(*cpu_, layout, c, in, 1);
  EXPECT_LE(relative_error(gpu.xi, cpu.xi), 1e-5);
  EXPECT_LE(relative_error(gpu.m, cpu.m), 1e-4);
  EXPECT_LE(relative_error(gpu.v, cpu.v), 1e-4);
  EXPECT_LE(relative_error(gpu.params, cpu.params), 1e-5);
  EXPECT_EQ(gpu.counters, cpu.counters);
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, CudaAscentGradientTest,
    ::testing::Values(AscentCase{8, {128, 128}, 4, 1024, 1, 10},  // LunarLander, R = 1
                      AscentCase{4, {128, 128}, 2, 1024, 27, 5},  // 32-row tiles
                      AscentCase{6, {64}, 3, 100, 3, 1},          // rows not a multiple of 16
                      AscentCase{4, {}, 2, 37, 2, 1},             // a linear model
                      AscentCase{8, {256, 256, 256}, 4, 50, 1, 2},
                      AscentCase{5, {33, 70}, 5, 300, 9, 3}));

TEST(CudaAscentGradient, RefusesMismatchedBuffersAndShapes) {
  GLADIUS_REQUIRE_CUDA();
  auto cuda = make_cuda_backend(0);
  const MlpLayout layout(MlpSpec{4, {16}, 2});
  auto buffer = cuda->allocate_array<float>(4096);
  auto action = cuda->allocate_array<std::int32_t>(64);
  float* x = buffer.data();
  AscentArgs loss;
  loss.replicas = 1;
  loss.batch = 8;
  loss.actions = 2;
  loss.lambda = x;
  loss.q_next = x;
  loss.xi = x + 512;
  loss.action = action.data();
  loss.mask = x;
  loss.grad_xi = x + 1024;
  loss.metrics = x + 2048;
  float* hidden = x + 3072;
  // loss.xi is not the forward's output.
  EXPECT_THROW(cuda->ascent_gradient(layout, x, x, 0, hidden, x + 256, loss, x + 1536),
               std::invalid_argument);
  // The network's outputs are not the loss's actions.
  AscentArgs three = loss;
  three.actions = 3;
  EXPECT_THROW(cuda->ascent_gradient(layout, x, x, 0, hidden, x + 512, three, x + 1536),
               std::invalid_argument);
  AscentArgs no_batch = loss;
  no_batch.batch = 0;
  EXPECT_THROW(cuda->ascent_gradient(layout, x, x, 0, hidden, x + 512, no_batch, x + 1536),
               std::invalid_argument);
  EXPECT_THROW(cuda->ascent_gradient(layout, x, x, 0, hidden, x + 512, loss, nullptr),
               std::invalid_argument);
}

}  // namespace
}  // namespace gladius
