// The behaviour-cloning cross-entropy over a batch of one replica, from the row function shared
// with the CUDA kernel (gladius/behavior_cloning.hpp). Templated so tests run it in float64.
#pragma once

#include <cstddef>
#include <cstdint>

#include "gladius/behavior_cloning.hpp"

namespace gladius::cpu {

// logits, grad_logits: B x A each; grad_logits overwritten, already / B. Returns the batch mean
// of the rows' cross-entropies.
template <class T>
T behavior_cloning_batch(int batch, int actions, const T* logits, const std::int32_t* action,
                         T* grad_logits) {
  const T scale = T(1) / T(batch);
  T loss = 0;
  for (int i = 0; i < batch; ++i) {
    const std::size_t row = static_cast<std::size_t>(i) * static_cast<std::size_t>(actions);
    loss += behavior_cloning_row<T>(logits + row, actions, action[i], scale, grad_logits + row);
  }
  return loss * scale;
}

}  // namespace gladius::cpu
