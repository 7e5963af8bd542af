#include "gladius/return_to_go.hpp"

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

namespace gladius {

std::vector<float> discounted_return_to_go(const Dataset& data, float gamma) {
  if (!(gamma >= 0.0f && gamma <= 1.0f)) {
    throw std::invalid_argument("return-to-go: gamma must be in [0, 1], not " +
                                std::to_string(gamma));
  }
  const std::size_t n = data.action.size();
  const std::size_t d = static_cast<std::size_t>(data.obs_dim);
  if (data.obs_dim < 1 || data.reward.size() != n || data.terminated.size() != n ||
      data.truncated.size() != n || data.obs.size() != n * d || data.next_obs.size() != n * d) {
    throw std::invalid_argument(
        "return-to-go: the dataset's reward, flag and observation arrays disagree in size");
  }
  std::vector<float> g(n);
  double following = 0;  // G_{t+1}, or 0 after an episode end
  for (std::size_t t = n; t-- > 0;) {
    bool ends = data.terminated[t] != 0 || data.truncated[t] != 0 || t + 1 == n;
    if (!ends) {
      const float* next = data.next_obs.data() + t * d;
      const float* start = data.obs.data() + (t + 1) * d;
      for (std::size_t i = 0; i < d && !ends; ++i) ends = next[i] != start[i];
    }
    const double value = data.reward[t] + (ends ? 0.0 : double(gamma) * following);
    g[t] = static_cast<float>(value);
    following = value;
  }
  return g;
}

}  // namespace gladius
