// Behaviour cloning of one row: the softmax cross-entropy of a behaviour model's logits z(s)
// against the logged action a, shared by the CPU backend and the CUDA kernels so that both
// compute the same function. Fitting pi_b(a|s) = softmax(z(s))[a] by maximum likelihood gives
// discrete BCQ the estimate of the data's policy that its action filter thresholds.
//
//   loss          = -log softmax(z)[a] = logsumexp_b z[b] - z[a]
//   dloss/dz[b]   = softmax(z)[b] - [b == a]
//
// The logsumexp and softmax subtract max_b z first (soft_policy at temperature 1), so both are
// finite for any finite logits.
#pragma once

#include <cstdint>

#include "gladius/host_device.hpp"
#include "gladius/soft_bellman.hpp"

namespace gladius {

// Cross-entropy of one row (n logits, logged action `action` in [0, n)); grad_logits receives
// its n gradients times `scale` (1/B). Returns the unscaled loss.
template <class T>
GLADIUS_HOST_DEVICE T behavior_cloning_row(const T* logits, int n, int action, T scale,
                                           T* grad_logits) {
  // softmax(z) into grad_logits; lse = logsumexp z.
  const T lse = soft_policy(logits, n, T(1), grad_logits);
  for (int j = 0; j < n; ++j) {
    const T indicator = j == action ? T(1) : T(0);
    grad_logits[j] = (grad_logits[j] - indicator) * scale;
  }
  return lse - logits[action];
}

// Behaviour-cloning loss-and-gradient (the row above) for R x B transitions. The logged actions
// are in [0, actions), as every loss assumes of the dataset it samples (Dataset's loader
// refuses any other); they are not checked here.
struct BehaviorCloningArgs {
  int replicas = 0;
  int batch = 0;
  int actions = 0;
  const float* logits = nullptr;         // R x B x A: the behaviour network's outputs on s
  const std::int32_t* action = nullptr;  // R x B: the logged actions
  float* grad_logits = nullptr;          // R x B x A, overwritten (already divided by B)
  float* loss_sum = nullptr;             // R, accumulated: += the batch's mean cross-entropy

  // Throws std::invalid_argument naming the operation, the field and what it must be.
  void validate() const;
};

}  // namespace gladius
