// The CPU reference MLP, templated on the scalar so that tests run it in float64 (Eigen). In
// float32 it is the CPU backend's own MLP (mlp_chunks.hpp: the register-blocked product over
// 128-row chunks, one thread), so the backend, the host MLP of evaluation and PPO, and this
// reference give the same bits; tests/cpu/core/test_cpu_mlp_kernels.cpp checks that float32 MLP
// against the float64 one.
//
// Forward, for layer l with weights W (out x in, row-major) and bias b:
//   Y = X W^T + b, then ReLU on every hidden layer (not the output layer).
// Backward, with G = dL/dY of the layer (after the ReLU mask for hidden layers):
//   dW = G^T X,  db = column sums of G,  dX = G W,  and dX *= [X > 0] when X is a ReLU output.
// With layer norm (gladius/mlp.hpp) a hidden layer is Z = X W^T, X_hat = the rows of Z
// normalised, Y = max(g X_hat + b, 0); its backward takes db = column sums of G, dg = column
// sums of G * X_hat, then G <- (A - mean(A) - X_hat mean(A X_hat)) / sigma row by row (A = g G)
// before dW and dX as above.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <type_traits>
#include <vector>

#include "gladius/mlp.hpp"
#include "host/cpu/mlp_chunks.hpp"

namespace gladius::cpu {

template <class T>
using RowMatrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using ConstRowMap = Eigen::Map<const RowMatrix<T>>;
template <class T>
using RowMap = Eigen::Map<RowMatrix<T>>;

// Forward of one replica over `rows` rows: hidden receives rows * hidden_total() activations
// (layer l at rows * hidden_offset(l)), output rows x output_dim.
template <class T>
void mlp_forward_reference(const MlpLayout& layout, int rows, const T* params, const T* input,
                           T* hidden, T* output) {
  if constexpr (std::is_same_v<T, float>) {
    forward_rows(layout, rows, params, input, hidden, output);
    return;
  }
  const T* x = input;
  const int last = layout.num_layers() - 1;
  for (int l = 0; l <= last; ++l) {
    const LayerSlice& layer = layout.layers()[l];
    T* y = l == last ? output : hidden + static_cast<std::size_t>(rows) * layout.hidden_offset(l);
    ConstRowMap<T> xm(x, rows, layer.in);
    ConstRowMap<T> w(params + layer.weight_offset, layer.out, layer.in);
    Eigen::Map<const Eigen::Matrix<T, 1, Eigen::Dynamic>> b(params + layer.bias_offset, layer.out);
    RowMap<T> ym(y, rows, layer.out);
    ym.noalias() = xm * w.transpose();
    if (layer.normalized) {
      RowMap<T> x_hat(hidden + static_cast<std::size_t>(rows) * layout.normalized_offset(l), rows,
                      layer.out);
      T* inverse_sigma = hidden + static_cast<std::size_t>(rows) * layout.inverse_sigma_offset(l);
      Eigen::Map<const Eigen::Matrix<T, 1, Eigen::Dynamic>> gain(params + layer.gain_offset,
                                                                 layer.out);
      for (int r = 0; r < rows; ++r) {
        const T mean = ym.row(r).mean();
        const T var = (ym.row(r).array() - mean).square().mean();
        inverse_sigma[r] = T(1) / std::sqrt(var + T(MlpSpec::kLayerNormEpsilon));
        x_hat.row(r) = (ym.row(r).array() - mean) * inverse_sigma[r];
        ym.row(r) = x_hat.row(r).cwiseProduct(gain);
      }
    }
    ym.rowwise() += b;
    if (l != last) ym = ym.cwiseMax(T(0));
    x = y;
  }
}

// Backward of one replica: grad_params (layout.stride(), overwritten; padding stays 0) and,
// when grad_input is not null, dL/dinput (rows x input_dim).
template <class T>
void mlp_backward_reference(const MlpLayout& layout, int rows, const T* params, const T* input,
                            const T* hidden, const T* grad_output, T* grad_params, T* grad_input) {
  if constexpr (std::is_same_v<T, float>) {
    backward_rows(layout, rows, params, input, hidden, grad_output, grad_params, grad_input);
    return;
  }
  std::fill(grad_params, grad_params + layout.stride(), T(0));
  const int last = layout.num_layers() - 1;
  RowMatrix<T> g = ConstRowMap<T>(grad_output, rows, layout.layers()[last].out);
  RowMatrix<T> g_prev;
  for (int l = last; l >= 0; --l) {
    const LayerSlice& layer = layout.layers()[l];
    const T* x =
        l == 0 ? input : hidden + static_cast<std::size_t>(rows) * layout.hidden_offset(l - 1);
    ConstRowMap<T> xm(x, rows, layer.in);
    ConstRowMap<T> w(params + layer.weight_offset, layer.out, layer.in);
    Eigen::Map<Eigen::Matrix<T, 1, Eigen::Dynamic>>(grad_params + layer.bias_offset, layer.out) =
        g.colwise().sum();
    if (layer.normalized) {
      ConstRowMap<T> x_hat(hidden + static_cast<std::size_t>(rows) * layout.normalized_offset(l),
                           rows, layer.out);
      const T* inverse_sigma =
          hidden + static_cast<std::size_t>(rows) * layout.inverse_sigma_offset(l);
      Eigen::Map<const Eigen::Matrix<T, 1, Eigen::Dynamic>> gain(params + layer.gain_offset,
                                                                 layer.out);
      Eigen::Map<Eigen::Matrix<T, 1, Eigen::Dynamic>>(grad_params + layer.gain_offset, layer.out) =
          g.cwiseProduct(x_hat).colwise().sum();
      for (int r = 0; r < rows; ++r) {
        const Eigen::Matrix<T, 1, Eigen::Dynamic> a = g.row(r).cwiseProduct(gain);
        const T mean_a = a.mean();
        const T mean_ax = a.cwiseProduct(x_hat.row(r)).mean();
        g.row(r) = ((a.array() - mean_a) - x_hat.row(r).array() * mean_ax) * inverse_sigma[r];
      }
    }
    RowMap<T>(grad_params + layer.weight_offset, layer.out, layer.in).noalias() =
        g.transpose() * xm;
    if (l == 0 && grad_input == nullptr) break;
    g_prev.noalias() = g * w;
    if (l == 0) {
      RowMap<T>(grad_input, rows, layer.in) = g_prev;
    } else {
      // The ReLU mask as a product: Eigen vectorises it, where select() runs ~5x slower.
      g.array() = g_prev.array() * (xm.array() > T(0)).template cast<T>();
    }
  }
}

}  // namespace gladius::cpu
