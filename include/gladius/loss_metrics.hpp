// The metric slots every loss accumulates into on the backend (docs/DESIGN.md section 2.2).
#pragma once

namespace gladius {

// Metrics accumulated on the device per replica (kNumMetrics floats each), read at log
// intervals. Descent adds its batch loss, the batch mean of Q(s)[a] and 1 step; ascent adds
// its batch loss D and 1 step. Off-GLADIUS's descent also adds the diagnostics of its loss: the
// batch means of the TD term rho(delta) and of the bias-correction term gamma^2 rho(e), the
// share of rows whose loss is negative, and keeps the largest |Q(s)[b]| seen (a running max, not
// a sum). The baselines leave those four at 0.
enum Metric : int {
  kDescentLossSum = 0,
  kMeanQSum = 1,
  kDescentSteps = 2,
  kAscentLossSum = 3,
  kAscentSteps = 4,
  kTdTermSum = 5,
  kDebiasTermSum = 6,
  kNegativeRowsSum = 7,
  kMaxAbsQ = 8,
  kNumMetrics = 9,
};

}  // namespace gladius
