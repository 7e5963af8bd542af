// Episode returns of a policy and their statistics.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/evaluation.hpp"
#include "host/eval/episode_runner.hpp"

namespace gladius {
namespace {

// The returns and lengths of `total` episodes, episode k in slot k, as run_episodes plays them;
// hooks() starts exactly `total` episodes.
struct EpisodeTally {
  explicit EpisodeTally(std::int64_t episodes)
      : returns(static_cast<std::size_t>(episodes), 0.0),
        lengths(static_cast<std::size_t>(episodes), 0),
        total(episodes) {}

  eval::EpisodeHooks hooks() {
    eval::EpisodeHooks h;
    h.may_start = [this] { return started < total ? (++started, true) : false; };
    h.on_step = [this](const eval::StepRecord& r) {
      returns[static_cast<std::size_t>(r.episode)] += r.reward;
      ++lengths[static_cast<std::size_t>(r.episode)];
    };
    return h;
  }

  std::vector<double> returns;
  std::vector<std::int64_t> lengths;
  std::int64_t total;
  std::int64_t started = 0;
};

}  // namespace

EvaluationSummary summarize_episodes(std::vector<double> returns,
                                     std::vector<std::int64_t> lengths) {
  if (returns.empty() || returns.size() != lengths.size()) {
    throw std::invalid_argument("summarize_episodes: needs as many lengths as returns, at least 1");
  }
  EvaluationSummary s;
  s.episodes = static_cast<int>(returns.size());
  const double n = static_cast<double>(returns.size());
  s.mean = std::accumulate(returns.begin(), returns.end(), 0.0) / n;
  double squares = 0;
  for (double r : returns) squares += (r - s.mean) * (r - s.mean);
  s.std = std::sqrt(squares / n);
  s.min = *std::min_element(returns.begin(), returns.end());
  s.max = *std::max_element(returns.begin(), returns.end());
  s.mean_length =
      static_cast<double>(std::accumulate(lengths.begin(), lengths.end(), std::int64_t{0})) / n;
  s.returns = std::move(returns);
  s.lengths = std::move(lengths);
  return s;
}

EvaluationSummary evaluate_policy(std::string_view env_id, BatchPolicy& policy, int episodes,
                                  std::uint64_t seed) {
  if (episodes < 1) {
    throw std::invalid_argument("evaluation needs at least 1 episode, got " +
                                std::to_string(episodes));
  }
  EpisodeTally tally(episodes);
  eval::run_episodes(env_id, policy, episodes, seed, tally.hooks());
  return summarize_episodes(std::move(tally.returns), std::move(tally.lengths));
}

std::vector<EvaluationSummary> evaluate_replica_policies(std::string_view env_id,
                                                         BatchPolicy& policy, int replicas,
                                                         int episodes, std::uint64_t seed) {
  if (replicas < 1 || episodes < 1) {
    throw std::invalid_argument("evaluation needs at least 1 replica and 1 episode, got " +
                                std::to_string(replicas) + " and " + std::to_string(episodes));
  }
  const std::int64_t total = std::int64_t(replicas) * episodes;
  if (policy.num_slots() != total) {
    throw std::invalid_argument("evaluate_replica_policies: the policy has " +
                                std::to_string(policy.num_slots()) + " slots, expected " +
                                std::to_string(total) + " (replicas x episodes)");
  }
  // Every copy takes one episode at the start (copy k plays episode k, in slot k) and no more.
  EpisodeTally tally(total);
  eval::EpisodeHooks hooks = tally.hooks();
  hooks.seed_of = [&](std::int64_t k) { return seed + static_cast<std::uint64_t>(k % episodes); };
  eval::run_episodes(env_id, policy, static_cast<int>(total), seed, hooks);
  const std::vector<double>& returns = tally.returns;
  const std::vector<std::int64_t>& lengths = tally.lengths;
  std::vector<EvaluationSummary> out;
  const auto e = static_cast<std::ptrdiff_t>(episodes);
  for (std::ptrdiff_t r = 0; r < replicas; ++r) {
    out.push_back(summarize_episodes(
        std::vector<double>(returns.begin() + r * e, returns.begin() + (r + 1) * e),
        std::vector<std::int64_t>(lengths.begin() + r * e, lengths.begin() + (r + 1) * e)));
  }
  return out;
}

}  // namespace gladius
