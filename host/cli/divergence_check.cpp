#include "host/cli/divergence_check.hpp"

#include <cmath>
#include <sstream>
#include <utility>
#include <vector>

#include "gladius/loss_metrics.hpp"

namespace gladius::cli {
namespace {

std::string describe(std::size_t replica, const char* quantity, double value) {
  std::ostringstream text;
  text << "replica " << replica << "'s " << quantity << " is " << value;
  return text.str();
}

constexpr std::size_t kSlots = kNumMetrics;

// The metric slots (gladius/loss_metrics.hpp) by name, for messages.
const char* metric_sum_name(std::size_t slot) {
  static const char* const kNames[kSlots] = {
      "descent loss sum", "mean Q sum",        "descent step count",
      "ascent loss sum",  "ascent step count", "TD term sum",
      "debias term sum",  "negative rows sum", "max |Q|"};
  return slot < kSlots ? kNames[slot] : "metric sum";
}

}  // namespace

std::optional<std::string> non_finite_metric(const TrainingMetrics& m, bool diagnostics) {
  std::vector<std::pair<const char*, const std::vector<double>*>> quantities = {
      {"descent_loss", &m.descent_loss}, {"ascent_loss", &m.ascent_loss}, {"mean_q", &m.mean_q}};
  if (diagnostics) {
    quantities.insert(
        quantities.end(),
        {{"td_term", &m.td_term}, {"debias_term", &m.debias_term}, {"max_abs_q", &m.max_abs_q}});
  }
  for (std::size_t r = 0; r < m.descent_loss.size(); ++r) {
    for (const auto& [name, values] : quantities) {
      if (r < values->size() && !std::isfinite((*values)[r])) {
        return describe(r, name, (*values)[r]);
      }
    }
  }
  return std::nullopt;
}

std::optional<std::string> non_finite_state(const TrainerState& state) {
  const std::size_t replicas = state.replicas > 0 ? static_cast<std::size_t>(state.replicas) : 0;
  for (std::size_t r = 0; r < replicas; ++r) {
    for (const NetworkState& n : state.networks) {
      const std::size_t stride = n.stride(), begin = r * stride;
      struct Section {
        const char* what;
        const std::vector<float>* values;
        bool second_moment;
      };
      std::vector<Section> sections = {{"params", &n.params, false}};
      if (n.optimized) {
        sections.push_back({"Adam m", &n.adam_m, false});
        sections.push_back({"Adam v", &n.adam_v, true});
      }
      for (const Section& s : sections) {
        for (std::size_t i = 0; i < stride && begin + i < s.values->size(); ++i) {
          const float v = (*s.values)[begin + i];
          if (!std::isfinite(v) || (s.second_moment && v < 0)) {
            std::ostringstream text;
            text << "replica " << r << "'s " << n.name << ' ' << s.what << " value " << i << " is "
                 << v;
            return text.str();
          }
        }
      }
    }
    for (std::size_t k = 0; k < kSlots; ++k) {
      const std::size_t i = r * kSlots + k;
      if (i < state.metric_sums.size() && !std::isfinite(state.metric_sums[i])) {
        return describe(r, metric_sum_name(k), state.metric_sums[i]);
      }
    }
  }
  return std::nullopt;
}

}  // namespace gladius::cli
