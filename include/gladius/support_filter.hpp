// The behaviour filter of discrete BCQ (Fujimoto, Conti, Ghavamzadeh and Pineau 2019), as a way
// of acting on a trained Q (docs/DESIGN.md section 12.6). A behaviour model pi_b(. | s), fitted
// to the dataset's logged actions, admits in state s the actions b with
//   pi_b(b | s) >= tau * max_c pi_b(c | s),   i.e.   z_b >= max_c z_c + log(tau)
// for its logits z (the softmax's normaliser cancels in the ratio). The policy then acts on Q over
// the admitted actions only. The most likely action is always admitted, so the set is never
// empty; tau = 0 admits every action (plain Q), tau = 1 the behaviour's most likely actions.
//
// The greedy policy of a Q trained offline fails where it picks an action that the data rarely
// takes in that state: Q's value there is an extrapolation that nothing in the loss corrected,
// and the states it leads to are outside the data as well (docs/REPRODUCTION.md section 2.7).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

namespace gladius {

// The smallest logit an admitted action may have: max z + log(tau); -inf for tau = 0.
inline double support_floor(const float* logits, int n, float tau) {
  if (!(tau > 0.0f)) return -std::numeric_limits<double>::infinity();
  return static_cast<double>(*std::max_element(logits, logits + n)) + std::log(double(tau));
}

// argmax_b Q(s, b) over the admitted actions, ties to the lowest action (as the plain greedy).
inline int filtered_greedy_action(const float* q, const float* logits, int n, float tau) {
  const double floor = support_floor(logits, n, tau);
  int best = -1;
  for (int b = 0; b < n; ++b) {
    if (static_cast<double>(logits[b]) < floor) continue;
    if (best < 0 || q[b] > q[best]) best = b;
  }
  return best;
}

// softmax(Q(s, .) / lambda) restricted to the admitted actions (0 elsewhere), into pi.
inline void filtered_soft_policy(const float* q, const float* logits, int n, float lambda,
                                 float tau, float* pi) {
  const double floor = support_floor(logits, n, tau);
  double top = -std::numeric_limits<double>::infinity();
  for (int b = 0; b < n; ++b) {
    if (static_cast<double>(logits[b]) >= floor) top = std::max(top, static_cast<double>(q[b]));
  }
  double sum = 0.0;
  for (int b = 0; b < n; ++b) {
    const double w = static_cast<double>(logits[b]) >= floor
                         ? std::exp((static_cast<double>(q[b]) - top) / lambda)
                         : 0.0;
    pi[b] = static_cast<float>(w);
    sum += w;
  }
  for (int b = 0; b < n; ++b) pi[b] = static_cast<float>(pi[b] / sum);
}

}  // namespace gladius
