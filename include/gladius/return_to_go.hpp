// The discounted return-to-go of every transition of a dataset: what the behaviour that wrote it
// earned from each (s, a) on, G_t = r_t + gamma G_{t+1} within an episode. Off-GLADIUS's
// mc_warm_start regresses Q on it (docs/DESIGN.md section 12.7).
#pragma once

#include <vector>

#include "gladius/dataset.hpp"

namespace gladius {

// G per row, in float64 sums. An episode ends at a row that is terminated or truncated, at the
// last row, and wherever the next row does not start at this row's s' (a dataset whose rows are
// not in episode order then gets short episodes rather than sums across unrelated rows). At an
// end G_t = r_t: nothing follows a termination, and what would follow a truncation is unknown.
// Throws std::invalid_argument unless gamma is in [0, 1] and the dataset's arrays agree in size.
std::vector<float> discounted_return_to_go(const Dataset& data, float gamma);

}  // namespace gladius
