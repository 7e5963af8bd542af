// Dataset consistency checks and the episode -> transition flattening.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/dataset.hpp"

namespace gladius {
namespace {

[[noreturn]] void fail(const std::string& origin, const std::string& what) {
  throw std::invalid_argument(origin + ": " + what);
}

void check_size(const std::string& origin, const char* field, std::size_t actual,
                std::size_t expected, const std::string& expected_how) {
  if (actual != expected) {
    fail(origin, std::string(field) + " has " + std::to_string(actual) + " entries, expected " +
                     std::to_string(expected) + " (" + expected_how + ")");
  }
}

void check_finite_rows(const std::string& origin, const char* field, const std::vector<float>& v,
                       int dim) {
  const auto d = static_cast<std::size_t>(dim);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      fail(origin, std::string(field) + " row " + std::to_string(i / d) + " column " +
                       std::to_string(i % d) + " is " + std::to_string(v[i]) +
                       "; observations must be finite");
    }
  }
}

void check_flags(const std::string& origin, const char* field, const std::vector<std::uint8_t>& v) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (v[i] > 1) {
      fail(origin, std::string(field) + " row " + std::to_string(i) + " is " +
                       std::to_string(v[i]) + "; flags must be 0 or 1");
    }
  }
}

}  // namespace

void Dataset::validate(const std::string& origin) const {
  if (obs_dim <= 0) fail(origin, "obs_dim is " + std::to_string(obs_dim) + ", must be positive");
  if (num_actions <= 0) {
    fail(origin, "num_actions is " + std::to_string(num_actions) + ", must be positive");
  }
  const std::size_t n = action.size();
  if (n == 0) fail(origin, "holds no transitions; a dataset needs at least one");
  const std::string per_row = "one per transition";
  const std::string per_obs =
      std::to_string(n) + " transitions x obs_dim " + std::to_string(obs_dim);
  check_size(origin, "obs", obs.size(), n * static_cast<std::size_t>(obs_dim), per_obs);
  check_size(origin, "next_obs", next_obs.size(), n * static_cast<std::size_t>(obs_dim), per_obs);
  check_size(origin, "reward", reward.size(), n, per_row);
  check_size(origin, "terminated", terminated.size(), n, per_row);
  check_size(origin, "truncated", truncated.size(), n, per_row);

  check_finite_rows(origin, "obs", obs, obs_dim);
  check_finite_rows(origin, "next_obs", next_obs, obs_dim);
  for (std::size_t i = 0; i < n; ++i) {
    if (action[i] < 0 || action[i] >= num_actions) {
      fail(origin, "action row " + std::to_string(i) + " is " + std::to_string(action[i]) +
                       ", outside [0, " + std::to_string(num_actions) + ")");
    }
    if (!std::isfinite(reward[i])) {
      fail(origin, "reward row " + std::to_string(i) + " is " + std::to_string(reward[i]) +
                       "; rewards must be finite");
    }
  }
  check_flags(origin, "terminated", terminated);
  check_flags(origin, "truncated", truncated);
}

Dataset flatten_episodes(const std::vector<Episode>& episodes, int obs_dim, int num_actions) {
  if (obs_dim <= 0) {
    throw std::invalid_argument("flatten_episodes: obs_dim is " + std::to_string(obs_dim) +
                                ", must be positive");
  }
  if (num_actions <= 0) {
    throw std::invalid_argument("flatten_episodes: num_actions is " + std::to_string(num_actions) +
                                ", must be positive");
  }
  const auto d = static_cast<std::size_t>(obs_dim);
  std::size_t total = 0;
  for (std::size_t e = 0; e < episodes.size(); ++e) {
    const Episode& ep = episodes[e];
    const std::string origin = "flatten_episodes: episode " + std::to_string(e);
    const std::size_t t = ep.actions.size();
    const std::string steps = std::to_string(t) + " steps";
    check_size(origin, "observations", ep.observations.size(), (t + 1) * d,
               "T + 1 = " + std::to_string(t + 1) + " rows x obs_dim " + std::to_string(obs_dim) +
                   " for " + steps);
    check_size(origin, "rewards", ep.rewards.size(), t, steps);
    check_size(origin, "terminations", ep.terminations.size(), t, steps);
    check_size(origin, "truncations", ep.truncations.size(), t, steps);
    total += t;
  }

  Dataset out;
  out.obs_dim = obs_dim;
  out.num_actions = num_actions;
  out.obs.reserve(total * d);
  out.next_obs.reserve(total * d);
  out.action.reserve(total);
  out.reward.reserve(total);
  out.terminated.reserve(total);
  out.truncated.reserve(total);
  for (std::size_t e = 0; e < episodes.size(); ++e) {
    const Episode& ep = episodes[e];
    const std::size_t t = ep.actions.size();
    const auto rows = ep.observations.begin();
    out.obs.insert(out.obs.end(), rows, rows + static_cast<std::ptrdiff_t>(t * d));
    out.next_obs.insert(out.next_obs.end(), rows + static_cast<std::ptrdiff_t>(d),
                        rows + static_cast<std::ptrdiff_t>((t + 1) * d));
    for (std::size_t i = 0; i < t; ++i) {
      const std::int64_t a = ep.actions[i];
      if (a < 0 || a >= num_actions) {
        throw std::invalid_argument(
            "flatten_episodes: episode " + std::to_string(e) + " actions row " + std::to_string(i) +
            " is " + std::to_string(a) + ", outside [0, " + std::to_string(num_actions) + ")");
      }
      out.action.push_back(static_cast<std::int32_t>(a));
      out.reward.push_back(static_cast<float>(ep.rewards[i]));
    }
    out.terminated.insert(out.terminated.end(), ep.terminations.begin(), ep.terminations.end());
    out.truncated.insert(out.truncated.end(), ep.truncations.begin(), ep.truncations.end());
  }
  out.validate("flatten_episodes");
  return out;
}

}  // namespace gladius
