// The discrete-CQL arithmetic of one row (Kumar et al. 2020, CQL(H) for discrete actions, as
// d3rlpy's DiscreteCQL), shared by the CPU backend and the CUDA kernels so that both compute
// the same function.
//
//   a*    = argmax_b Q(s', b)                        (online network: double DQN)
//   y     = r + gamma m Q_target(s', a*)             (constant: no gradient through y)
//   delta = Q(s, a) - y
//   td    = huber(delta) = delta^2 / 2 if |delta| <= 1, |delta| - 1/2 otherwise
//   cons  = logsumexp_b Q(s, b) - Q(s, a)
//   loss  = td + alpha cons
//   dloss/dQ(s, b) = clamp(delta, -1, 1) [b == a] + alpha (softmax_b Q(s, .) - [b == a])
//
// Huber with threshold 1 (smooth L1), as d3rlpy uses for its DQN family: on the large TD errors
// of the first iterations it keeps the gradient bounded, and near the fixed point it is the
// squared loss.
#pragma once

#include "gladius/host_device.hpp"
#include "gladius/soft_bellman.hpp"

namespace gladius {

template <class T>
struct CqlRowResult {
  T loss;          // td + alpha cons
  T conservative;  // cons
  T q_sa;          // Q(s, a), for the mean-Q metric
};

template <class T>
GLADIUS_HOST_DEVICE int row_argmax(const T* q, int n) {
  int best = 0;
  for (int j = 1; j < n; ++j) best = q[j] > q[best] ? j : best;
  return best;
}

// The huber loss (threshold 1) of delta; *slope receives its derivative.
template <class T>
GLADIUS_HOST_DEVICE T huber(T delta, T* slope) {
  if (delta > T(1)) {
    *slope = T(1);
    return delta - T(0.5);
  }
  if (delta < T(-1)) {
    *slope = T(-1);
    return -delta - T(0.5);
  }
  *slope = delta;
  return T(0.5) * delta * delta;
}

// CQL loss of one row and its gradient w.r.t. Q(s, .) (n values, times `scale` = 1/B).
// q_next (online) only picks a*; q_target_next supplies its value. Both are constants.
template <class T>
GLADIUS_HOST_DEVICE CqlRowResult<T> cql_row(const T* q_s, const T* q_next, const T* q_target_next,
                                            int n, int action, T reward, T mask, T gamma, T alpha,
                                            T scale, T* grad_q_s) {
  const int best = row_argmax(q_next, n);
  const T target = reward + gamma * mask * q_target_next[best];
  const T q_sa = q_s[action];
  T slope = 0;
  const T td = huber(q_sa - target, &slope);
  // softmax(Q(s, .)) into grad_q_s; lse = V at temperature 1.
  const T lse = soft_policy(q_s, n, T(1), grad_q_s);
  const T conservative = lse - q_sa;
  for (int j = 0; j < n; ++j) {
    const T indicator = j == action ? T(1) : T(0);
    grad_q_s[j] = (slope * indicator + alpha * (grad_q_s[j] - indicator)) * scale;
  }
  return {td + alpha * conservative, conservative, q_sa};
}

// Discrete-CQL loss-and-gradient (gladius/cql.hpp) for R x B transitions. Metrics: descent
// adds the batch loss (TD + alpha * conservative), the batch mean of Q(s)[a] and 1 step;
// ascent adds the conservative term alone and 1 step, so the logs show both.
struct CqlArgs {
  int replicas = 0;
  int batch = 0;
  int actions = 0;
  float gamma = 0.99f;
  float alpha = 1.0f;
  const float* q = nullptr;              // R x B x A: online Q(s)
  const float* q_next = nullptr;         // R x B x A: online Q(s'), picks argmax
  const float* q_target_next = nullptr;  // R x B x A: target Q(s'), values it
  const std::int32_t* action = nullptr;  // R x B
  const float* reward = nullptr;         // R x B
  const float* mask = nullptr;           // R x B
  float* grad_q = nullptr;               // R x B x A: w.r.t. Q(s), overwritten (already / B)
  float* metrics = nullptr;              // R x kNumMetrics, accumulated

  // Throws std::invalid_argument naming the operation, the field and what it must be.
  void validate() const;
};

}  // namespace gladius
