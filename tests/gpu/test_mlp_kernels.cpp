// The fused MLP forward and backward of the CUDA backend against the CPU backend, on fresh
// random inputs: paper shapes and odd ones (rows not a multiple of the tile, a linear model,
// width 256, three hidden layers, R = 1 and R = 5, padded replica strides).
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

struct MlpCase {
  int input_dim;
  std::vector<int> hidden;
  int output_dim;
  int rows;
  int replicas;
  int stride_pad;  // extra floats between replicas' input blocks
};

void PrintTo(const MlpCase& c, std::ostream* os) {
  *os << MlpSpec{c.input_dim, c.hidden, c.output_dim}.describe() << " rows=" << c.rows
      << " R=" << c.replicas << " pad=" << c.stride_pad;
}

struct MlpInputs {
  std::vector<float> params, input, grad_output;
  std::size_t input_stride = 0;
};

struct MlpResult {
  std::vector<float> hidden, output, grad_params, grad_input;
};

MlpInputs random_inputs(const MlpLayout& layout, const MlpCase& c, std::mt19937_64& rng) {
  MlpInputs in;
  in.params = gpu_test::random_params(layout, c.replicas, rng);
  in.input_stride = std::size_t(c.rows) * c.input_dim + c.stride_pad;
  in.input = gpu_test::random_floats(in.input_stride * c.replicas, rng, -2.0f, 2.0f);
  in.grad_output = gpu_test::random_floats(std::size_t(c.replicas) * c.rows * c.output_dim, rng);
  return in;
}

// Forward then backward on `backend`; every output starts as NaN. With backward_hidden, the
// backward runs on that hidden cache instead of the forward's (result.hidden stays the
// forward's).
MlpResult run_mlp(Backend& backend, const MlpLayout& layout, int replicas, int rows,
                  const MlpInputs& in, bool with_grad_input,
                  const std::vector<float>* backward_hidden = nullptr) {
  const std::size_t R = replicas, n = rows;
  auto params = upload(backend, in.params);
  auto input = upload(backend, in.input);
  auto grad_output = upload(backend, in.grad_output);
  auto hidden =
      gpu_test::poisoned(backend, std::max<std::size_t>(1, R * n * layout.hidden_total()));
  auto output = gpu_test::poisoned(backend, R * n * layout.spec().output_dim);
  auto grad_params = gpu_test::poisoned(backend, R * layout.stride());
  auto grad_input = gpu_test::poisoned(backend, R * n * layout.spec().input_dim);
  backend.mlp_forward(layout, replicas, rows, params.data(), input.data(), in.input_stride,
                      hidden.data(), output.data());
  MlpResult result;
  result.hidden = download(backend, hidden.data(), R * n * layout.hidden_total());
  if (backward_hidden != nullptr && !backward_hidden->empty()) {
    backend.copy_to_device(hidden.data(), backward_hidden->data(),
                           backward_hidden->size() * sizeof(float));
  }
  backend.mlp_backward(layout, replicas, rows, params.data(), input.data(), in.input_stride,
                       hidden.data(), grad_output.data(), grad_params.data(),
                       with_grad_input ? grad_input.data() : nullptr);
  result.output = download(backend, output);
  result.grad_params = download(backend, grad_params);
  if (with_grad_input) result.grad_input = download(backend, grad_input);
  return result;
}

// Replica r's share of the inputs, as a one-replica problem.
MlpInputs replica_inputs(const MlpLayout& layout, const MlpCase& c, const MlpInputs& in, int r) {
  MlpInputs one;
  one.params = gpu_test::slice(in.params, r * layout.stride(), layout.stride());
  one.input_stride = in.input_stride;
  one.input = gpu_test::slice(in.input, r * in.input_stride, in.input_stride);
  const std::size_t out_block = std::size_t(c.rows) * c.output_dim;
  one.grad_output = gpu_test::slice(in.grad_output, r * out_block, out_block);
  return one;
}

class CudaMlpTest : public gpu_test::CudaVsCpu<::testing::TestWithParam<MlpCase>> {};

TEST_P(CudaMlpTest, ForwardAndBackwardMatchCpu) {
  const MlpCase& c = GetParam();
  SCOPED_TRACE("seed " + std::to_string(seed_));
  const MlpLayout layout(MlpSpec{c.input_dim, c.hidden, c.output_dim});
  std::mt19937_64 rng(seed_);
  const MlpInputs in = random_inputs(layout, c, rng);
  const MlpResult gpu = run_mlp(*cuda_, layout, c.replicas, c.rows, in, true);
  // The CPU backward runs on the GPU's hidden cache. Where a pre-activation lies within rounding
  // of zero the two forwards may disagree on its ReLU, and a backward through another mask
  // differs by far more than rounding. On the device, the two largest R = 5 shapes once showed
  // 2e-4 to 5e-3 relative gradient errors in replica 0's lower layers alone while the forwards
  // agreed to 1e-5: what one flipped unit does. With the same masks both compute one function.
  const MlpResult cpu = run_mlp(*cpu_, layout, c.replicas, c.rows, in, true, &gpu.hidden);

  EXPECT_LE(relative_error(gpu.output, cpu.output), 1e-5) << "output";
  if (layout.hidden_total() > 0) {
    EXPECT_LE(relative_error(gpu.hidden, cpu.hidden), 1e-5) << "hidden";
  }
  EXPECT_LE(relative_error(gpu.grad_params, cpu.grad_params), 1e-4) << "grad_params";
  EXPECT_LE(relative_error(gpu.grad_input, cpu.grad_input), 1e-4) << "grad_input";
  // Each layer on its own too: a small layer's error must not hide under a large one.
  for (int r = 0; r < c.replicas; ++r) {
    for (const LayerSlice& s : layout.layers()) {
      const std::size_t base = r * layout.stride();
      EXPECT_LE(
          relative_error(gpu_test::slice(gpu.grad_params, base + s.weight_offset, s.out * s.in),
                         gpu_test::slice(cpu.grad_params, base + s.weight_offset, s.out * s.in)),
          1e-4)
          << "dW of layer " << s.in << "->" << s.out << " replica " << r;
      EXPECT_LE(relative_error(gpu_test::slice(gpu.grad_params, base + s.bias_offset, s.out),
                               gpu_test::slice(cpu.grad_params, base + s.bias_offset, s.out)),
                1e-4)
          << "db of layer " << s.in << "->" << s.out << " replica " << r;
    }
  }
  const std::vector<bool> pad = gpu_test::padding_mask(layout);
  for (std::size_t j = 0; j < gpu.grad_params.size(); ++j) {
    if (pad[j % layout.stride()]) {
      ASSERT_EQ(gpu.grad_params[j], 0.0f) << "padding float " << j << " of grad_params";
    }
  }
}

TEST_P(CudaMlpTest, BackwardIsDeterministic) {
  const MlpCase& c = GetParam();
  SCOPED_TRACE("seed " + std::to_string(seed_));
  const MlpLayout layout(MlpSpec{c.input_dim, c.hidden, c.output_dim});
  std::mt19937_64 rng(seed_);
  const MlpInputs in = random_inputs(layout, c, rng);
  const MlpResult first = run_mlp(*cuda_, layout, c.replicas, c.rows, in, true);
  const MlpResult second = run_mlp(*cuda_, layout, c.replicas, c.rows, in, true);
  const MlpResult no_input_grad = run_mlp(*cuda_, layout, c.replicas, c.rows, in, false);
  EXPECT_TRUE(bit_equal(first.grad_params, second.grad_params));
  EXPECT_TRUE(bit_equal(first.grad_input, second.grad_input));
  EXPECT_TRUE(bit_equal(first.output, second.output));
  EXPECT_TRUE(bit_equal(first.grad_params, no_input_grad.grad_params))
      << "grad_params must not depend on whether grad_input is requested";
}

// At least 8 replicas, so that a replica alone and among the others can take different tile
// heights (kernels/kernels.hpp mlp_tile_rows) for the larger row counts: the bits must not change.
TEST_P(CudaMlpTest, ReplicaIsIndependentOfItsNeighbours) {
  MlpCase c = GetParam();
  c.replicas = std::max(c.replicas, 8);
  SCOPED_TRACE("seed " + std::to_string(seed_));
  const MlpLayout layout(MlpSpec{c.input_dim, c.hidden, c.output_dim});
  std::mt19937_64 rng(seed_);
  const MlpInputs in = random_inputs(layout, c, rng);
  const MlpResult all = run_mlp(*cuda_, layout, c.replicas, c.rows, in, true);
  for (int r : {0, c.replicas - 1}) {
    const MlpResult alone =
        run_mlp(*cuda_, layout, 1, c.rows, replica_inputs(layout, c, in, r), true);
    const std::size_t out_block = std::size_t(c.rows) * c.output_dim;
    const std::size_t hidden_block = std::size_t(c.rows) * layout.hidden_total();
    const std::size_t input_block = std::size_t(c.rows) * c.input_dim;
    EXPECT_TRUE(bit_equal(alone.output, gpu_test::slice(all.output, r * out_block, out_block)))
        << "output of replica " << r;
    EXPECT_TRUE(
        bit_equal(alone.hidden, gpu_test::slice(all.hidden, r * hidden_block, hidden_block)))
        << "hidden of replica " << r;
    EXPECT_TRUE(bit_equal(alone.grad_params,
                          gpu_test::slice(all.grad_params, r * layout.stride(), layout.stride())))
        << "grad_params of replica " << r;
    EXPECT_TRUE(
        bit_equal(alone.grad_input, gpu_test::slice(all.grad_input, r * input_block, input_block)))
        << "grad_input of replica " << r;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, CudaMlpTest,
    ::testing::Values(MlpCase{8, {128, 128}, 4, 2048, 1, 0},         // LunarLander, descent rows
                      MlpCase{4, {128, 128}, 2, 1024, 5, 0},         // CartPole, ascent rows
                      MlpCase{6, {128, 128}, 3, 1000, 5, 13},        // Acrobot, odd rows, padded
                      MlpCase{8, {}, 4, 333, 5, 0},                  // linear model
                      MlpCase{16, {256, 256}, 4, 77, 2, 0},          // widest hidden
                      MlpCase{5, {37, 200, 64}, 7, 65, 3, 5},        // three odd hidden layers
                      MlpCase{256, {256}, 256, 40, 1, 0},            // widest at both ends
                      MlpCase{3, {1}, 1, 1, 1, 0},                   // one row, one unit
                      MlpCase{8, {128, 128, 128}, 4, 3000, 5, 0}));  // 3 hidden, > 8 slices

}  // namespace
}  // namespace gladius
