// The soft-Bellman arithmetic of one row, shared by the CPU backend and the CUDA kernels so that
// both compute the same function (docs/DESIGN.md section 1).
//
//   V(s)   = lambda logsumexp_a(Q(s,a) / lambda) = M + lambda log sum_a exp((Q(s,a) - M) / lambda)
//   pi(a|s) = softmax_a(Q(s,a) / lambda)
//
// Subtracting M = max_a Q keeps every exponent <= 0, so the sum lies in [1, |A|]: finite for any
// finite Q and any lambda > 0 (tested for |Q| <= 1e4 and lambda in [1e-3, 1e2]).
#pragma once

#include <cstddef>
#include <cstdint>

#include "gladius/host_device.hpp"
#include "gladius/loss_metrics.hpp"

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

// The shape of one replica's descent loss: the paper's squared residual by default, or one of
// the stabilisers below (docs/DESIGN.md section 12). Per replica, so that a grid over them trains
// in one launch.
//   debias_weight  beta in [0, 1]: the loss is rho(delta) - beta gamma^2 rho(e). beta = 1 is the
//                  paper; beta = 0 drops the bias correction (plain residual gradient), which is
//                  exact when the environment is deterministic given (s, a).
//   huber          kappa >= 0: rho(x) = x^2 for |x| <= kappa, 2 kappa |x| - kappa^2 beyond (equal
//                  value and slope at kappa); 0 means rho(x) = x^2 everywhere.
//   abs_residual   1: the row's loss is |rho(delta) - beta gamma^2 rho(e)|, so no row can lower
//                  the loss by growing e = m V(s') - xi(s)[a] past delta.
//   debias_cap     c in (0, 1], or 0 (off): a row whose correction beta gamma^2 rho(e) exceeds
//                  c rho(delta) takes (1 - c) rho(delta) as its loss instead, with that
//                  function's gradient (e's and xi's part drop out). With a xi that fits
//                  E[m V(s') | s, a], the correction of an environment that is deterministic
//                  given (s, a) is 0, so a row where it is larger than the TD term itself measures
//                  xi's misfit, and it is there that the descent step lowers its loss by moving
//                  V(s') away from xi (docs/REPRODUCTION.md section 2.13).
struct DescentShape {
  float debias_weight = 1.0f;
  float huber = 0.0f;
  int abs_residual = 0;
  float debias_cap = 0.0f;
  bool operator==(const DescentShape&) const = default;
};

// rho(x) and rho'(x) / 2 of the shape above (kappa = 0: x^2 and x).
template <class T>
GLADIUS_HOST_DEVICE T residual_penalty(T x, T kappa) {
  if (kappa > T(0)) {
    const T ax = x < T(0) ? -x : x;
    if (ax > kappa) return T(2) * kappa * ax - kappa * kappa;
  }
  return x * x;
}

template <class T>
GLADIUS_HOST_DEVICE T residual_half_slope(T x, T kappa) {
  if (kappa > T(0)) return x > kappa ? kappa : (x < -kappa ? -kappa : x);
  return x;
}

// Per-row values of the descent loss (one transition (s, a, r, s', m)).
template <class T>
struct DescentRowResult {
  T loss;      // rho(delta) - beta gamma^2 rho(e), |that|, or a capped row's (1 - c) rho(delta)
  T q_sa;      // Q(s)[a], for the mean-Q metric
  T td;        // rho(delta): the TD term
  T debias;    // gamma^2 rho(e): the bias-correction term before its weight beta
  T negative;  // 1 when rho(delta) - beta gamma^2 rho(e) < 0 (before any absolute value), else 0
};

// Descent loss of one row and its output gradients, each multiplied by `scale` (1/|B1|):
//   delta = r + gamma m V(s') - Q(s)[a],   e = m V(s') - xi(s)[a]
//   l     = rho(delta) - beta gamma^2 rho(e),   loss = l, or |l| with abs_residual (s = sign l)
//   dL/dQ(s)[b]  = -s rho'(delta) [b == a]
//   dL/dQ(s')[b] = s gamma m (rho'(delta) - beta gamma rho'(e)) pi(b|s')
// and, with debias_cap c > 0 on a row where beta gamma^2 rho(e) > c rho(delta):
//   loss = (1 - c) rho(delta),  dL/dQ(s)[b] = -(1 - c) rho'(delta) [b == a],
//   dL/dQ(s')[b] = (1 - c) gamma m rho'(delta) pi(b|s').
// With the paper's shape (beta 1, squared, no abs) these are -2 delta and
// 2 gamma m (delta - gamma e) pi, the same bits as the formula written that way.
// grad_q_s and grad_q_next each receive n values. Requires n <= kMaxActions.
template <class T>
GLADIUS_HOST_DEVICE DescentRowResult<T> descent_row(const T* q_s, const T* q_next, int n,
                                                    int action, T reward, T mask, T xi_sa, T gamma,
                                                    T lambda, T scale, T* grad_q_s, T* grad_q_next,
                                                    T debias_weight = T(1), T huber = T(0),
                                                    bool abs_residual = false,
                                                    T debias_cap = T(0)) {
  const T v_next = soft_policy(q_next, n, lambda, grad_q_next);  // grad_q_next holds pi
  const T q_sa = q_s[action];
  const T delta = reward + gamma * mask * v_next - q_sa;
  const T e = mask * v_next - xi_sa;
  const T td = residual_penalty(delta, huber);
  const T debias = gamma * gamma * residual_penalty(e, huber);
  T loss = td - debias_weight * debias;
  const T negative = loss < T(0) ? T(1) : T(0);
  // sign scales the whole row's gradient, beta_row the correction's part of it.
  T sign = T(1);
  T beta_row = debias_weight;
  if (debias_cap > T(0) && debias_weight * debias > debias_cap * td) {
    sign = T(1) - debias_cap;
    beta_row = T(0);
    loss = sign * td;
  } else if (abs_residual && loss < T(0)) {
    sign = T(-1);
    loss = -loss;
  }
  const T d_delta = residual_half_slope(delta, huber);
  const T d_e = residual_half_slope(e, huber);
  const T coef = T(2) * gamma * mask * (d_delta - beta_row * gamma * d_e) * sign * scale;
  for (int j = 0; j < n; ++j) {
    grad_q_s[j] = j == action ? T(-2) * d_delta * sign * scale : T(0);
    grad_q_next[j] *= coef;
  }
  return {loss, q_sa, td, debias, negative};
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

// Descent loss-and-gradient (docs/DESIGN.md section 1) for R x B transitions.
struct DescentArgs {
  int replicas = 0;
  int batch = 0;
  int actions = 0;
  float gamma = 0.99f;
  const float* lambda = nullptr;         // R
  const DescentShape* shape = nullptr;   // R; null: the paper's loss for every replica
  const float* q = nullptr;              // R x 2B x A: Q(s) rows then Q(s') rows
  const float* xi = nullptr;             // R x B x A: xi(s)
  const std::int32_t* action = nullptr;  // R x B
  const float* reward = nullptr;         // R x B
  const float* mask = nullptr;           // R x B
  float* grad_q = nullptr;               // R x 2B x A, overwritten (already divided by B)
  float* metrics = nullptr;              // R x kNumMetrics, accumulated

  // Throws std::invalid_argument naming the operation, the field and what it must be.
  void validate() const;
};

// Ascent (xi-regression) loss-and-gradient: D = mean (m V(s') - xi(s)[a])^2.
struct AscentArgs {
  int replicas = 0;
  int batch = 0;
  int actions = 0;
  const float* lambda = nullptr;         // R
  const float* q_next = nullptr;         // R blocks of B x A: Q(s')
  const float* xi = nullptr;             // R x B x A: xi(s)
  const std::int32_t* action = nullptr;  // R x B
  const float* mask = nullptr;           // R x B
  float* grad_xi = nullptr;              // R x B x A, overwritten (already divided by B)
  float* metrics = nullptr;              // R x kNumMetrics, accumulated
  // Floats from one replica's q_next block to the next; 0 means B x A (packed).
  std::size_t q_next_replica_stride = 0;

  // Throws std::invalid_argument naming the operation, the field and what it must be.
  void validate() const;
};

}  // namespace gladius
