// The soft-Bellman losses over a batch of one replica, from the row functions shared with the
// CUDA kernels (gladius/soft_bellman.hpp). Templated so tests run them in float64.
#pragma once

#include <cstdint>

#include "gladius/soft_bellman.hpp"

namespace gladius::cpu {

template <class T>
struct DescentBatchResult {
  T loss;    // mean over the batch of delta^2 - gamma^2 e^2
  T mean_q;  // mean over the batch of Q(s)[a]
};

// q: 2B x A (Q(s) rows then Q(s') rows); xi: B x A; grad_q: 2B x A, overwritten, already / B.
template <class T>
DescentBatchResult<T> descent_batch(int batch, int actions, T gamma, T lambda, const T* q,
                                    const T* xi, const std::int32_t* action, const T* reward,
                                    const T* mask, T* grad_q) {
  const T scale = T(1) / T(batch);
  T loss = 0, q_sum = 0;
  for (int i = 0; i < batch; ++i) {
    const std::size_t s_row = static_cast<std::size_t>(i) * actions;
    const std::size_t next_row = static_cast<std::size_t>(batch + i) * actions;
    const auto row = descent_row<T>(q + s_row, q + next_row, actions, action[i], reward[i], mask[i],
                                    xi[s_row + action[i]], gamma, lambda, scale, grad_q + s_row,
                                    grad_q + next_row);
    loss += row.loss;
    q_sum += row.q_sa;
  }
  return {loss * scale, q_sum * scale};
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
