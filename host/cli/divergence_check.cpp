#include "host/cli/divergence_check.hpp"

#include <cmath>
#include <sstream>
#include <utility>
#include <vector>

namespace gladius::cli {
namespace {

std::string describe(std::size_t replica, const char* quantity, double value) {
  std::ostringstream text;
  text << "replica " << replica << "'s " << quantity << " is " << value;
  return text.str();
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

std::optional<std::string> non_finite_state(const Checkpoint& c) {
  for (std::size_t r = 0; r < c.replicas.size(); ++r) {
    const ReplicaState& s = c.replicas[r];
    const std::pair<const char*, const std::vector<float>*> sections[] = {
        {"q params", &s.q_params},   {"q Adam m", &s.q_adam_m},   {"q Adam v", &s.q_adam_v},
        {"xi params", &s.xi_params}, {"xi Adam m", &s.xi_adam_m}, {"xi Adam v", &s.xi_adam_v}};
    for (const auto& [name, values] : sections) {
      for (std::size_t i = 0; i < values->size(); ++i) {
        if (!std::isfinite((*values)[i])) {
          std::ostringstream text;
          text << "replica " << r << "'s " << name << " value " << i << " is " << (*values)[i];
          return text.str();
        }
      }
    }
  }
  return std::nullopt;
}

}  // namespace gladius::cli
