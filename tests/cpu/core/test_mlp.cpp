// The MLP: layout, forward against a naive loop, backward against central differences (float64),
// and orthogonal initialisation.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "gladius/mlp.hpp"
#include "host/cpu/mlp_reference.hpp"
#include "tests/cpu/core/test_support.hpp"

namespace gladius {
namespace {

using test::central_difference;
using test::random_vector;
using test::relative_error;

// A naive forward written as plain loops, independent of Eigen; with layer norm each hidden
// row is normalised by its mean and population variance before gain, shift and ReLU.
std::vector<double> naive_forward(const MlpLayout& layout, int rows, const std::vector<double>& p,
                                  const std::vector<double>& input) {
  std::vector<double> x = input;
  const int last = layout.num_layers() - 1;
  for (int l = 0; l <= last; ++l) {
    const LayerSlice& layer = layout.layers()[l];
    std::vector<double> y(static_cast<std::size_t>(rows) * layer.out);
    for (int r = 0; r < rows; ++r) {
      double* row = y.data() + static_cast<std::size_t>(r) * layer.out;
      for (int o = 0; o < layer.out; ++o) {
        double acc = layer.normalized ? 0.0 : p[layer.bias_offset + o];
        for (int i = 0; i < layer.in; ++i) {
          acc += p[layer.weight_offset + static_cast<std::size_t>(o) * layer.in + i] *
                 x[static_cast<std::size_t>(r) * layer.in + i];
        }
        row[o] = acc;
      }
      if (layer.normalized) {
        double mean = 0, var = 0;
        for (int o = 0; o < layer.out; ++o) mean += row[o] / layer.out;
        for (int o = 0; o < layer.out; ++o) var += (row[o] - mean) * (row[o] - mean) / layer.out;
        for (int o = 0; o < layer.out; ++o) {
          row[o] = p[layer.gain_offset + o] * (row[o] - mean) /
                       std::sqrt(var + double(MlpSpec::kLayerNormEpsilon)) +
                   p[layer.bias_offset + o];
        }
      }
      if (l != last) {
        for (int o = 0; o < layer.out; ++o) row[o] = std::max(row[o], 0.0);
      }
    }
    x = std::move(y);
  }
  return x;
}

struct Shape {
  MlpSpec spec;
  int rows;
};

class MlpShapes : public ::testing::TestWithParam<Shape> {};

std::vector<double> random_params(const MlpLayout& layout, std::uint64_t seed) {
  std::vector<double> p(layout.stride(), 0.0);
  const auto values = random_vector<double>(layout.stride(), seed, -0.7, 0.7);
  for (const LayerSlice& l : layout.layers()) {
    for (std::size_t k = 0; k < static_cast<std::size_t>(l.in) * l.out; ++k) {
      p[l.weight_offset + k] = values[l.weight_offset + k];
    }
    for (int k = 0; k < l.out; ++k) p[l.bias_offset + k] = values[l.bias_offset + k];
    // Gains around 1, of either sign's neighbourhood kept away from 0.
    if (l.normalized) {
      for (int k = 0; k < l.out; ++k) p[l.gain_offset + k] = 1.0 + values[l.bias_offset + k];
    }
  }
  return p;
}

TEST_P(MlpShapes, ForwardMatchesNaiveLoops) {
  const MlpLayout layout(GetParam().spec);
  const int rows = GetParam().rows;
  const auto p = random_params(layout, 11);
  const auto x =
      random_vector<double>(static_cast<std::size_t>(rows) * layout.spec().input_dim, 12);
  std::vector<double> hidden(rows * layout.hidden_total() + 1);
  std::vector<double> out(static_cast<std::size_t>(rows) * layout.spec().output_dim);
  cpu::mlp_forward_reference<double>(layout, rows, p.data(), x.data(), hidden.data(), out.data());
  const auto expected = naive_forward(layout, rows, p, x);
  ASSERT_EQ(out.size(), expected.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    ASSERT_LT(relative_error(out[i], expected[i]), 1e-12) << "output " << i;
  }
  // float32 forward agrees with float64 to float rounding.
  std::vector<float> pf(p.begin(), p.end()), xf(x.begin(), x.end());
  std::vector<float> hf(hidden.size()), of(out.size());
  cpu::mlp_forward_reference<float>(layout, rows, pf.data(), xf.data(), hf.data(), of.data());
  for (std::size_t i = 0; i < out.size(); ++i) {
    ASSERT_LT(std::abs(of[i] - out[i]), 1e-4 * (1 + std::abs(out[i]))) << "output " << i;
  }
}

TEST_P(MlpShapes, BackwardMatchesCentralDifferences) {
  const MlpLayout layout(GetParam().spec);
  const int rows = GetParam().rows;
  const int in = layout.spec().input_dim, out_dim = layout.spec().output_dim;
  auto p = random_params(layout, 21);
  auto x = random_vector<double>(static_cast<std::size_t>(rows) * in, 22);
  const auto g = random_vector<double>(static_cast<std::size_t>(rows) * out_dim, 23);
  std::vector<double> hidden(rows * layout.hidden_total() + 1);
  std::vector<double> out(static_cast<std::size_t>(rows) * out_dim);
  // The scalar whose gradient backward computes: sum of grad_output * output.
  auto objective = [&] {
    cpu::mlp_forward_reference<double>(layout, rows, p.data(), x.data(), hidden.data(), out.data());
    double s = 0;
    for (std::size_t i = 0; i < out.size(); ++i) s += g[i] * out[i];
    return s;
  };
  objective();
  std::vector<double> grad_p(layout.stride(), -1.0), grad_x(x.size());
  cpu::mlp_backward_reference<double>(layout, rows, p.data(), x.data(), hidden.data(), g.data(),
                                      grad_p.data(), grad_x.data());
  std::vector<bool> real(layout.stride(), false);
  for (const LayerSlice& l : layout.layers()) {
    for (std::size_t k = 0; k < static_cast<std::size_t>(l.in) * l.out; ++k) {
      real[l.weight_offset + k] = true;
    }
    for (int k = 0; k < l.out; ++k) real[l.bias_offset + k] = true;
    if (l.normalized) {
      for (int k = 0; k < l.out; ++k) real[l.gain_offset + k] = true;
    }
  }
  constexpr double kStep = 1e-6;
  for (std::size_t k = 0; k < layout.stride(); ++k) {
    if (!real[k]) {
      ASSERT_EQ(grad_p[k], 0.0) << "padding float " << k << " got a gradient";
      continue;
    }
    const double fd = central_difference(objective, p[k], kStep);
    ASSERT_LT(relative_error(grad_p[k], fd, 1e-4), 1e-5) << "parameter " << k;
  }
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double fd = central_difference(objective, x[k], kStep);
    ASSERT_LT(relative_error(grad_x[k], fd, 1e-4), 1e-5) << "input " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, MlpShapes,
    ::testing::Values(Shape{MlpSpec{4, {}, 2}, 7},          // linear model
                      Shape{MlpSpec{3, {5}, 2}, 9},         // one hidden layer
                      Shape{MlpSpec{6, {7, 5, 6}, 3}, 11},  // three hidden layers
                      Shape{MlpSpec{8, {16, 16}, 4}, 5},    // the paper's shape, narrowed
                      Shape{MlpSpec{2, {40}, 1}, 3},        // wider than input and rows
                      // Layer norm: one, three and the paper's two hidden layers.
                      Shape{MlpSpec{3, {5}, 2, true}, 9}, Shape{MlpSpec{6, {7, 5, 6}, 3, true}, 11},
                      Shape{MlpSpec{8, {16, 16}, 4, true}, 5},
                      Shape{MlpSpec{4, {}, 2, true}, 7}));  // no hidden layer: nothing to norm

TEST(MlpLayout, OffsetsAreAlignedAndDisjoint) {
  const MlpLayout layout(MlpSpec{8, {128, 128}, 4});
  EXPECT_EQ(layout.num_parameters(), 8u * 128 + 128 + 128u * 128 + 128 + 128u * 4 + 4);
  std::size_t end = 0;
  for (const LayerSlice& l : layout.layers()) {
    EXPECT_EQ(l.weight_offset % MlpLayout::kAlignFloats, 0u);
    EXPECT_EQ(l.bias_offset % MlpLayout::kAlignFloats, 0u);
    EXPECT_GE(l.weight_offset, end);
    EXPECT_GE(l.bias_offset, l.weight_offset + static_cast<std::size_t>(l.in) * l.out);
    end = l.bias_offset + l.out;
  }
  EXPECT_GE(layout.stride(), end);
  EXPECT_EQ(layout.stride() % MlpLayout::kAlignFloats, 0u);
  EXPECT_EQ(layout.hidden_total(), 256u);
  EXPECT_EQ(layout.hidden_offset(1), 128u);
}

TEST(MlpLayout, LayerNormAddsAGainPerHiddenLayerAndItsCache) {
  const MlpLayout plain(MlpSpec{8, {128, 128}, 4});
  const MlpLayout layout(MlpSpec{8, {128, 128}, 4, true});
  EXPECT_EQ(layout.num_parameters(), plain.num_parameters() + 2 * 128);
  std::size_t end = 0;
  for (int i = 0; i < layout.num_layers(); ++i) {
    const LayerSlice& l = layout.layers()[i];
    EXPECT_EQ(l.normalized, i < 2);
    EXPECT_GE(l.weight_offset, end);
    EXPECT_GE(l.bias_offset, l.weight_offset + static_cast<std::size_t>(l.in) * l.out);
    end = l.bias_offset + l.out;
    if (l.normalized) {
      EXPECT_EQ(l.gain_offset % MlpLayout::kAlignFloats, 0u);
      EXPECT_GE(l.gain_offset, end);
      end = l.gain_offset + l.out;
    }
  }
  EXPECT_GE(layout.stride(), end);
  // Per row: both layers' activations, both layers' x_hat, one 1 / sigma per layer.
  EXPECT_EQ(layout.hidden_total(), 2u * 256 + 2);
  EXPECT_EQ(layout.hidden_offset(1), 128u);
  EXPECT_EQ(layout.normalized_offset(0), 256u);
  EXPECT_EQ(layout.normalized_offset(1), 384u);
  EXPECT_EQ(layout.inverse_sigma_offset(0), 512u);
  EXPECT_EQ(layout.inverse_sigma_offset(1), 513u);
  EXPECT_EQ(layout.spec().describe(), "8-128-128-4 layer-norm");
  EXPECT_NE(layout.spec(), plain.spec());
}

TEST(MlpLayout, RejectsBadShapes) {
  EXPECT_THROW(MlpLayout(MlpSpec{0, {128}, 4}), std::invalid_argument);
  EXPECT_THROW(MlpLayout(MlpSpec{4, {128}, 0}), std::invalid_argument);
  EXPECT_THROW(MlpLayout(MlpSpec{4, {128, -1}, 2}), std::invalid_argument);
  EXPECT_EQ(MlpSpec({8, {128, 128}, 4}).describe(), "8-128-128-4");
}

TEST(OrthogonalInit, WeightsAreScaledOrthogonalAndBiasesZero) {
  const MlpLayout layout(MlpSpec{8, {128, 128}, 4});
  std::vector<float> p(layout.stride(), 7.0f);
  const float gain = std::sqrt(2.0f);
  orthogonal_init(layout, 5, gain, p.data());
  for (const LayerSlice& l : layout.layers()) {
    Eigen::MatrixXd w(l.out, l.in);
    for (int o = 0; o < l.out; ++o)
      for (int i = 0; i < l.in; ++i) w(o, i) = p[l.weight_offset + o * l.in + i] / gain;
    // Tall: columns orthonormal (W^T W = I); wide: rows orthonormal (W W^T = I).
    const Eigen::MatrixXd gram =
        l.out >= l.in ? Eigen::MatrixXd(w.transpose() * w) : Eigen::MatrixXd(w * w.transpose());
    EXPECT_LT((gram - Eigen::MatrixXd::Identity(gram.rows(), gram.cols())).cwiseAbs().maxCoeff(),
              1e-5);
    for (int k = 0; k < l.out; ++k) EXPECT_EQ(p[l.bias_offset + k], 0.0f);
  }
  // Layer norm's gains start at 1, and its weights are those of the plain network.
  const MlpLayout normed(MlpSpec{8, {128, 128}, 4, true});
  std::vector<float> q(normed.stride(), 7.0f);
  orthogonal_init(normed, 5, gain, q.data());
  for (int i = 0; i < normed.num_layers(); ++i) {
    const LayerSlice& a = layout.layers()[i];
    const LayerSlice& b = normed.layers()[i];
    for (int k = 0; k < a.out * a.in; ++k)
      ASSERT_EQ(q[b.weight_offset + k], p[a.weight_offset + k]);
    for (int k = 0; b.normalized && k < b.out; ++k) EXPECT_EQ(q[b.gain_offset + k], 1.0f);
  }
  std::vector<float> again(layout.stride()), other(layout.stride());
  orthogonal_init(layout, 5, gain, again.data());
  orthogonal_init(layout, 6, gain, other.data());
  EXPECT_EQ(p, again);
  EXPECT_NE(p, other);
}

}  // namespace
}  // namespace gladius
