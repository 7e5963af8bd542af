// The discrete-CQL loss over a batch of one replica, from the row function shared with the
// CUDA kernel (gladius/cql.hpp). Templated so tests run it in float64.
#pragma once

#include <cstddef>
#include <cstdint>

#include "gladius/cql.hpp"

namespace gladius::cpu {

template <class T>
struct CqlBatchResult {
  T loss;          // batch mean of td + alpha cons
  T conservative;  // batch mean of cons
  T mean_q;        // batch mean of Q(s)[a]
};

// q, q_next, q_target_next, grad_q: B x A each; grad_q overwritten, already / B.
template <class T>
CqlBatchResult<T> cql_batch(int batch, int actions, T gamma, T alpha, const T* q, const T* q_next,
                            const T* q_target_next, const std::int32_t* action, const T* reward,
                            const T* mask, T* grad_q) {
  const T scale = T(1) / T(batch);
  T loss = 0, conservative = 0, q_sum = 0;
  for (int i = 0; i < batch; ++i) {
    const std::size_t row = static_cast<std::size_t>(i) * static_cast<std::size_t>(actions);
    const auto result = cql_row<T>(q + row, q_next + row, q_target_next + row, actions, action[i],
                                   reward[i], mask[i], gamma, alpha, scale, grad_q + row);
    loss += result.loss;
    conservative += result.conservative;
    q_sum += result.q_sa;
  }
  return {loss * scale, conservative * scale, q_sum * scale};
}

}  // namespace gladius::cpu
