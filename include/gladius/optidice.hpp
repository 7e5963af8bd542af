// The OptiDICE arithmetic of one row (Lee et al. 2021, "OptiDICE: Offline Policy Optimization
// via Stationary Distribution Correction Estimation", arXiv:2106.10783, Sections 3-4), shared
// by the CPU backend and the CUDA kernels. f is the soft-chi^2 divergence
//   f(x) = x log x - x + 1 for 0 < x < 1,  (x - 1)^2 / 2 for x >= 1,
// whose (f')^-1 is w(y) = exp(y) for y < 0, y + 1 for y >= 0, so the closed-form correction
// w*_nu(s, a) = max(0, (f')^-1(e_nu(s, a) / alpha)) is w(e / alpha) (never clipped by the max),
// and g(y) = f(w(y)) = exp(y) (y - 1) + 1 for y < 0, y^2 / 2 for y >= 0.
//
// Per transition (s, a, r, s', m) and initial state s0, with e = r + gamma m nu(s') - nu(s):
//   nu loss     (1 - gamma) nu(s0) - alpha g(e / alpha) + w(e / alpha) e
//   d/de of the last two terms is exactly w(e / alpha) (the closed form is the inner argmax),
//   so dL/dnu(s) = -w, dL/dnu(s') = gamma m w, dL/dnu(s0) = 1 - gamma.
//   w network   (e_sg - e_phi(s)[a])^2, e_sg = e with no gradient: e_phi regresses the
//               advantage, so w_phi = w(e_phi(s)[a] / alpha) is a per-(s, a) correction
//               (the authors' code, e_loss_type "mse").
//   policy      weighted behaviour cloning: -w_phi log softmax(logits(s))[a], w_phi constant.
#pragma once

#include "gladius/host_device.hpp"
#include "gladius/soft_bellman.hpp"

namespace gladius {

// w(y) = (f')^-1(y) of the soft-chi^2 f.
template <class T>
GLADIUS_HOST_DEVICE T soft_chi2_weight(T y) {
  return y < T(0) ? math_exp(y) : y + T(1);
}

// g(y) = f(w(y)).
template <class T>
GLADIUS_HOST_DEVICE T soft_chi2_f_of_weight(T y) {
  return y < T(0) ? math_exp(y) * (y - T(1)) + T(1) : T(0.5) * y * y;
}

template <class T>
struct OptiDiceRowResult {
  T nu_loss;      // (1 - gamma) nu(s0) - alpha g + w e
  T w_loss;       // (e - e_phi[a])^2
  T policy_loss;  // -w_phi log pi(a|s)
  T nu_s;         // nu(s), for the mean-value metric
};

// All three losses of one row and their output gradients, each times `scale` (1/B).
// logits and e_phi hold n values; grad_logits and grad_e_phi receive n values.
template <class T>
GLADIUS_HOST_DEVICE OptiDiceRowResult<T> optidice_row(T nu_s, T nu_next, T nu_init, const T* e_phi,
                                                      const T* logits, int n, int action, T reward,
                                                      T mask, T gamma, T alpha, T scale,
                                                      T* grad_nu_s, T* grad_nu_next,
                                                      T* grad_nu_init, T* grad_e_phi,
                                                      T* grad_logits) {
  const T e = reward + gamma * mask * nu_next - nu_s;
  const T y = e / alpha;
  const T w = soft_chi2_weight(y);
  *grad_nu_s = -w * scale;
  *grad_nu_next = gamma * mask * w * scale;
  *grad_nu_init = (T(1) - gamma) * scale;

  const T diff = e - e_phi[action];
  for (int j = 0; j < n; ++j) grad_e_phi[j] = j == action ? T(-2) * diff * scale : T(0);

  const T w_phi = soft_chi2_weight(e_phi[action] / alpha);
  // softmax(logits) into grad_logits; log pi(a|s) = logits[a] - logsumexp(logits).
  const T lse = soft_policy(logits, n, T(1), grad_logits);
  for (int j = 0; j < n; ++j)
    grad_logits[j] = w_phi * (grad_logits[j] - (j == action ? T(1) : T(0))) * scale;
  return {(T(1) - gamma) * nu_init - alpha * soft_chi2_f_of_weight(y) + w * e, diff * diff,
          -w_phi * (logits[action] - lse), nu_s};
}

// OptiDICE loss-and-gradient (gladius/optidice.hpp) for R x B transitions and R x B initial
// states. Metrics: descent adds the nu loss, the batch mean of nu(s) (in the mean-Q slot) and
// 1 step; ascent adds the w-network regression loss and 1 step.
struct OptiDiceArgs {
  int replicas = 0;
  int batch = 0;
  int actions = 0;
  float gamma = 0.99f;
  float alpha = 1.0f;
  const float* nu = nullptr;             // R x 2B: nu(s) rows then nu(s') rows
  const float* nu_init = nullptr;        // R x B: nu(s0)
  const float* e = nullptr;              // R x B x A: the w network's e_phi(s)
  const float* logits = nullptr;         // R x B x A: the policy network's logits(s)
  const std::int32_t* action = nullptr;  // R x B
  const float* reward = nullptr;         // R x B
  const float* mask = nullptr;           // R x B
  float* grad_nu = nullptr;              // R x 2B, overwritten (already / B)
  float* grad_nu_init = nullptr;         // R x B, overwritten
  float* grad_e = nullptr;               // R x B x A, overwritten
  float* grad_logits = nullptr;          // R x B x A, overwritten
  float* metrics = nullptr;              // R x kNumMetrics, accumulated

  // Throws std::invalid_argument naming the operation, the field and what it must be.
  void validate() const;
};

}  // namespace gladius
