// The soft-Bellman losses over a batch of one replica, from the row functions shared with the
// CUDA kernels (gladius/soft_bellman.hpp). Templated so tests run them in float64.
#pragma once

#include <cstdint>

#include "gladius/soft_bellman.hpp"

namespace gladius::cpu {

template <class T>
struct DescentBatchResult {
  T loss;       // mean over the batch of the row losses
  T mean_q;     // mean over the batch of Q(s)[a]
  T td;         // mean of rho(delta)
  T debias;     // mean of gamma^2 rho(e)
  T negative;   // share of rows whose loss is negative
  T max_abs_q;  // largest |Q(s)[b]| over the batch's s rows and every action
};

// q: 2B x A (Q(s) rows then Q(s') rows); xi: B x A; grad_q: 2B x A, overwritten, already / B.
template <class T>
DescentBatchResult<T> descent_batch(int batch, int actions, T gamma, T lambda, const T* q,
                                    const T* xi, const std::int32_t* action, const T* reward,
                                    const T* mask, T* grad_q,
                                    const DescentShape& shape = DescentShape{}) {
  const T scale = T(1) / T(batch);
  T loss = 0, q_sum = 0, td = 0, debias = 0, negative = 0, max_abs_q = 0;
  for (int i = 0; i < batch; ++i) {
    const std::size_t s_row = static_cast<std::size_t>(i) * actions;
    const std::size_t next_row = static_cast<std::size_t>(batch + i) * actions;
    const auto row = descent_row<T>(q + s_row, q + next_row, actions, action[i], reward[i], mask[i],
                                    xi[s_row + action[i]], gamma, lambda, scale, grad_q + s_row,
                                    grad_q + next_row, T(shape.debias_weight), T(shape.huber),
                                    shape.abs_residual != 0, T(shape.debias_cap));
    loss += row.loss;
    q_sum += row.q_sa;
    td += row.td;
    debias += row.debias;
    negative += row.negative;
    for (int j = 0; j < actions; ++j) {
      const T a = q[s_row + j] < T(0) ? -q[s_row + j] : q[s_row + j];
      max_abs_q = a > max_abs_q ? a : max_abs_q;
    }
  }
  return {loss * scale, q_sum * scale, td * scale, debias * scale, negative * scale, max_abs_q};
}

// q_next: B x A (Q(s')); xi: B x A; grad_xi: B x A, overwritten, already / B. Returns D.
template <class T>
T ascent_batch(int batch, int actions, T lambda, const T* q_next, const T* xi,
               const std::int32_t* action, const T* mask, T* grad_xi) {
  const T scale = T(1) / T(batch);
  T loss = 0;
  for (int i = 0; i < batch; ++i) {
    const std::size_t row = static_cast<std::size_t>(i) * actions;
    loss += ascent_row<T>(q_next + row, xi + row, actions, action[i], mask[i], lambda, scale,
                          grad_xi + row);
  }
  return loss * scale;
}

}  // namespace gladius::cpu
