// Adam hyper-parameters and the update of one parameter, shared by host and device.
#pragma once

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

}  // namespace gladius
