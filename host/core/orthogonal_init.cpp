// Orthogonal initialisation, as torch.nn.init.orthogonal_: draw a Gaussian matrix, take the Q
// factor of its QR decomposition with the signs of R's diagonal folded in (so Q is Haar
// distributed), transpose when the matrix is wide, and scale by the gain.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>

#include "gladius/mlp.hpp"
#include "gladius/philox.hpp"

namespace gladius {
namespace {

// Standard normal draws from Philox + Box-Muller, counter = (index, tensor, 0, 0).
double gaussian(std::uint64_t seed, std::uint32_t tensor, std::uint32_t index) {
  const Philox4x32 bits = philox4x32_10(Philox4x32{{index, tensor, 0x6f727468u, 0}}, seed);
  const double u1 = (static_cast<double>(bits.v[0]) + 1.0) / 4294967296.0;  // (0, 1]
  const double u2 = static_cast<double>(bits.v[1]) / 4294967296.0;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace

void orthogonal_init(const MlpLayout& layout, std::uint64_t seed, float gain, float* params) {
  std::fill(params, params + layout.stride(), 0.0f);
  std::uint32_t tensor = 0;
  for (const LayerSlice& layer : layout.layers()) {
    const int rows = std::max(layer.out, layer.in);
    const int cols = std::min(layer.out, layer.in);
    Eigen::MatrixXd gauss(rows, cols);
    std::uint32_t index = 0;
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) gauss(i, j) = gaussian(seed, tensor, index++);
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(gauss);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(rows, cols);
    const Eigen::MatrixXd r = qr.matrixQR().topRows(cols).triangularView<Eigen::Upper>();
    for (int j = 0; j < cols; ++j) {
      if (r(j, j) < 0) q.col(j) *= -1.0;
    }
    // q is rows x cols with orthonormal columns; W (out x in) is q or its transpose.
    float* w = params + layer.weight_offset;
    for (int o = 0; o < layer.out; ++o) {
      for (int i = 0; i < layer.in; ++i) {
        const double value = layer.out >= layer.in ? q(o, i) : q(i, o);
        w[static_cast<std::size_t>(o) * layer.in + i] = static_cast<float>(gain * value);
      }
    }
    if (layer.normalized) std::fill_n(params + layer.gain_offset, layer.out, 1.0f);
    ++tensor;
  }
}

}  // namespace gladius
