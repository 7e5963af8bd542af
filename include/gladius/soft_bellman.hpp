// The soft-Bellman arithmetic of one row, shared by the CPU backend and the CUDA kernels so that
// both compute the same function (DESIGN.md section 1).
//
//   V(s)   = lambda logsumexp_a(Q(s,a) / lambda) = M + lambda log sum_a exp((Q(s,a) - M) / lambda)
//   pi(a|s) = softmax_a(Q(s,a) / lambda)
//
// Subtracting M = max_a Q keeps every exponent <= 0, so the sum lies in [1, |A|]: finite for any
// finite Q and any lambda > 0 (tested for |Q| <= 1e4 and lambda in [1e-3, 1e2]).
#pragma once

#include "gladius/host_device.hpp"

namespace gladius {

template <class T>
GLADIUS_HOST_DEVICE T row_max(const T* q, int n) {
  T m = q[0];
  for (int j = 1; j < n; ++j) m = q[j] > m ? q[j] : m;
  return m;
}

// V = lambda * logsumexp(q / lambda), stable.
template <class T>
GLADIUS_HOST_DEVICE T soft_value(const T* q, int n, T lambda) {
  const T m = row_max(q, n);
  T sum = 0;
  for (int j = 0; j < n; ++j) sum += math_exp((q[j] - m) / lambda);
  return m + lambda * math_log(sum);
}

// pi = softmax(q / lambda), stable; returns V as a by-product.
template <class T>
GLADIUS_HOST_DEVICE T soft_policy(const T* q, int n, T lambda, T* pi) {
  const T m = row_max(q, n);
  T sum = 0;
  for (int j = 0; j < n; ++j) {
    pi[j] = math_exp((q[j] - m) / lambda);
    sum += pi[j];
  }
  const T inv = T(1) / sum;
  for (int j = 0; j < n; ++j) pi[j] *= inv;
  return m + lambda * math_log(sum);
}

// Per-row values of the descent loss (one transition (s, a, r, s', m)).
template <class T>
struct DescentRowResult {
  T loss;  // delta^2 - gamma^2 e^2
  T q_sa;  // Q(s)[a], for the mean-Q metric
};

// Descent loss of one row and its output gradients, each multiplied by `scale` (1/|B1|):
//   delta = r + gamma m V(s') - Q(s)[a],   e = m V(s') - xi(s)[a]
//   loss  = delta^2 - gamma^2 e^2
//   dL/dQ(s)[b]  = -2 delta [b == a]
//   dL/dQ(s')[b] = 2 gamma m (delta - gamma e) pi(b|s')
// grad_q_s and grad_q_next each receive n values. Requires n <= kMaxActions.
template <class T>
GLADIUS_HOST_DEVICE DescentRowResult<T> descent_row(const T* q_s, const T* q_next, int n,
                                                    int action, T reward, T mask, T xi_sa, T gamma,
                                                    T lambda, T scale, T* grad_q_s,
                                                    T* grad_q_next) {
  const T v_next = soft_policy(q_next, n, lambda, grad_q_next);  // grad_q_next holds pi
  const T q_sa = q_s[action];
  const T delta = reward + gamma * mask * v_next - q_sa;
  const T e = mask * v_next - xi_sa;
  const T coef = T(2) * gamma * mask * (delta - gamma * e) * scale;
  for (int j = 0; j < n; ++j) {
    grad_q_s[j] = j == action ? T(-2) * delta * scale : T(0);
    grad_q_next[j] *= coef;
  }
  return {delta * delta - gamma * gamma * e * e, q_sa};
}

// Ascent (xi-regression) loss of one row and its gradient w.r.t. xi(s)[.], times `scale`:
//   e = m V(s') - xi(s)[a],  loss = e^2,  dD/dxi(s)[b] = -2 e [b == a].
template <class T>
GLADIUS_HOST_DEVICE T ascent_row(const T* q_next, const T* xi_s, int n, int action, T mask,
                                 T lambda, T scale, T* grad_xi_s) {
  const T e = mask * soft_value(q_next, n, lambda) - xi_s[action];
  for (int j = 0; j < n; ++j) grad_xi_s[j] = j == action ? T(-2) * e * scale : T(0);
  return e * e;
}

// The most actions any kernel supports (rows are held in registers).
inline constexpr int kMaxActions = 64;

}  // namespace gladius
