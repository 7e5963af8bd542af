// What a trainer reports at a log interval (docs/DESIGN.md sections 2.2 and 12.3).
#pragma once

#include <cstdint>
#include <vector>

namespace gladius {

// Per-replica means over the iterations since the last read.
struct TrainingMetrics {
  std::int64_t iteration = 0;  // iterations completed so far
  std::vector<double> descent_loss;
  std::vector<double> ascent_loss;
  std::vector<double> mean_q;
  // Off-GLADIUS's loss diagnostics (0 for the baselines): the means of the TD term rho(delta)
  // and of the bias-correction term gamma^2 rho(e) over the descent batches, the share of
  // descent rows whose loss was negative, and the largest |Q(s)[b]| of any descent batch.
  std::vector<double> td_term;
  std::vector<double> debias_term;
  std::vector<double> negative_rows;
  std::vector<double> max_abs_q;
};

// What a log interval reads besides the metrics (host copies; never inside the training loop):
// per replica, the L2 norms of the gradients of the last Q and xi updates, and the share of a
// fixed set of probe states on which each action is greedy (argmax Q), to see a policy collapse
// or swing.
struct ProbeDiagnostics {
  std::vector<double> q_grad_norm;
  std::vector<double> xi_grad_norm;
  std::vector<std::vector<double>> greedy_share;  // replica x action
  // With the behaviour filter: the behaviour network's mean cross-entropy on the descent batches
  // since the last probe, per replica (else empty).
  std::vector<double> behavior_loss;
};

}  // namespace gladius
