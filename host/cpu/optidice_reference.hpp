// The OptiDICE losses over a batch of one replica, from the row function shared with the CUDA
// kernel (gladius/optidice.hpp). Templated so tests run them in float64.
#pragma once

#include <cstddef>
#include <cstdint>

#include "gladius/optidice.hpp"

namespace gladius::cpu {

template <class T>
struct OptiDiceBatchResult {
  T nu_loss;  // batch means of the three losses
  T w_loss;
  T policy_loss;
  T mean_nu;  // batch mean of nu(s)
};

// nu, grad_nu: 2B (nu(s) then nu(s')); nu_init, grad_nu_init: B; e, logits, grad_e,
// grad_logits: B x A. Gradients overwritten, already / B.
template <class T>
OptiDiceBatchResult<T> optidice_batch(int batch, int actions, T gamma, T alpha, const T* nu,
                                      const T* nu_init, const T* e, const T* logits,
                                      const std::int32_t* action, const T* reward, const T* mask,
                                      T* grad_nu, T* grad_nu_init, T* grad_e, T* grad_logits) {
  const T scale = T(1) / T(batch);
  OptiDiceBatchResult<T> sum{0, 0, 0, 0};
  for (int i = 0; i < batch; ++i) {
    const std::size_t row = static_cast<std::size_t>(i) * static_cast<std::size_t>(actions);
    const auto res =
        optidice_row<T>(nu[i], nu[batch + i], nu_init[i], e + row, logits + row, actions, action[i],
                        reward[i], mask[i], gamma, alpha, scale, grad_nu + i, grad_nu + batch + i,
                        grad_nu_init + i, grad_e + row, grad_logits + row);
    sum.nu_loss += res.nu_loss;
    sum.w_loss += res.w_loss;
    sum.policy_loss += res.policy_loss;
    sum.mean_nu += res.nu_s;
  }
  return {sum.nu_loss * scale, sum.w_loss * scale, sum.policy_loss * scale, sum.mean_nu * scale};
}

}  // namespace gladius::cpu
