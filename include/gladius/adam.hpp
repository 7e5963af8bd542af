// Adam hyper-parameters and the update of one parameter, shared by host and device.
#pragma once

#include <cstddef>
#include <cstdint>

#include "gladius/host_device.hpp"

namespace gladius {

struct AdamConfig {
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
};

// One Adam update of one parameter at 1-based step t (Kingma & Ba 2015, Algorithm 1, as
// torch.optim.Adam without weight decay):
//   m <- b1 m + (1-b1) g;  v <- b2 v + (1-b2) g^2
//   p <- p - lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)
// bias1 = 1 - b1^t and bias2 = 1 - b2^t are passed in, computed once per step by
// adam_bias_correction so that every backend rounds them the same way.
// Two optional stabilisers (0 turns each off and leaves the plain update's bits):
//   grad_clip > 0:     g <- clamp(g, -grad_clip, grad_clip) first (torch clip_grad_value_);
//   weight_decay > 0:  p <- p (1 - lr weight_decay) before the step (decoupled, torch AdamW).
template <class T>
GLADIUS_HOST_DEVICE void adam_update(T& p, T& m, T& v, T g, T lr, T beta1, T beta2, T eps, T bias1,
                                     T bias2, T grad_clip = T(0), T weight_decay = T(0)) {
  if (grad_clip > T(0)) g = g > grad_clip ? grad_clip : (g < -grad_clip ? -grad_clip : g);
  if (weight_decay > T(0)) p = mul_rn(p, T(1) - mul_rn(lr, weight_decay));
  // Products rounded on their own (host_device.hpp mul_rn): the device rounds as the host.
  m = add_rn(mul_rn(beta1, m), mul_rn(T(1) - beta1, g));
  v = add_rn(mul_rn(beta2, v), mul_rn(mul_rn(T(1) - beta2, g), g));
  const T m_hat = m / bias1;
  const T v_hat = v / bias2;
  p -= lr * m_hat / (math_sqrt(v_hat) + eps);
}

// 1 - beta^t, evaluated in double and rounded to float (t is 1-based).
GLADIUS_HOST_DEVICE float adam_bias_correction(float beta, long long t) {
  return static_cast<float>(1.0 - pow(static_cast<double>(beta), static_cast<double>(t)));
}

// The step size at 1-based time t of a StepSize-like schedule: c1, or c1 / (c2 + t).
GLADIUS_HOST_DEVICE float scheduled_step_size(float c1, float c2, int inverse_time, long long t) {
  return inverse_time != 0
             ? static_cast<float>(c1 / (static_cast<double>(c2) + static_cast<double>(t)))
             : c1;
}

// Per-replica optimizer step: the step size lr_t = c1 when constant, c1 / (c2 + t) for the
// theory's schedule (t: AdamArgs::schedule_clock + 1), and the two optional stabilisers of the
// step (gladius/adam.hpp adam_update): elementwise gradient clipping and decoupled weight decay.
struct StepSize {
  float c1 = 3e-4f;
  float c2 = 0.0f;
  std::int32_t inverse_time = 0;
  float grad_clip = 0.0f;     // > 0: each gradient value clamped to [-grad_clip, grad_clip]
  float weight_decay = 0.0f;  // > 0: p <- (1 - lr_t weight_decay) p before the Adam step
  std::int32_t pad_ = 0;
};

// One Adam step (Kingma & Ba, with bias correction) over R x stride floats. Reads the
// network's step counter t0 = *step, uses t = t0 + 1 for the bias correction, and leaves
// *step = t0 + 1. The step-size schedule runs on its own clock, the ascent-descent iteration
// (paper Algorithm 1 indexes both tau_1,t and tau_2,t by the iteration t): lr = c1, or
// c1 / (c2 + *schedule_clock + 1). Keeping xi's schedule on the iteration clock (not on its
// xi_steps-times-faster step count) keeps xi faster than Q, which the saddle point needs.
struct AdamArgs {
  int replicas = 0;
  std::size_t stride = 0;
  float* params = nullptr;
  const float* grads = nullptr;
  float* m = nullptr;
  float* v = nullptr;
  const StepSize* step_size = nullptr;  // R
  AdamConfig config;
  std::int64_t* step = nullptr;                  // one counter
  const std::int64_t* schedule_clock = nullptr;  // one counter: iterations completed

  // Throws std::invalid_argument naming the operation, the field and what it must be.
  void validate() const;
};

}  // namespace gladius
