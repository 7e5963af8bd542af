// Exact-count collection of whole episodes (paper Section 7).
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "gladius/collection.hpp"
#include "host/eval/episode_runner.hpp"

namespace gladius {

CollectedEpisodes collect_episodes(std::string_view env_id, BatchPolicy& policy,
                                   std::int64_t transitions, std::uint64_t first_seed) {
  if (transitions < 1) {
    throw std::invalid_argument("collection needs at least 1 transition, got " +
                                std::to_string(transitions));
  }
  // Episodes run in parallel and end out of order, so which episodes the dataset holds is
  // decided afterwards, in episode order: 0, 1, ... until the count is reached. New episodes
  // start only while the steps taken so far fall short of the count; since every started
  // episode runs to its end, the started ones (a contiguous range 0..K) always suffice, and at
  // most num_slots() episodes are run beyond what the dataset keeps.
  std::vector<Episode> episodes;
  std::int64_t steps_taken = 0;
  eval::EpisodeHooks hooks;
  hooks.may_start = [&] { return steps_taken < transitions; };
  hooks.on_start = [&](std::int64_t k, std::span<const float> first) {
    if (static_cast<std::size_t>(k) >= episodes.size()) {
      episodes.resize(static_cast<std::size_t>(k) + 1);
    }
    Episode& e = episodes[static_cast<std::size_t>(k)];
    e.observations.assign(first.begin(), first.end());
    e.seed = first_seed + static_cast<std::uint64_t>(k);  // run_episodes' reset(seed + k)
  };
  hooks.on_step = [&](const eval::StepRecord& r) {
    Episode& e = episodes[static_cast<std::size_t>(r.episode)];
    e.observations.insert(e.observations.end(), r.next_observation.begin(),
                          r.next_observation.end());
    e.actions.push_back(r.action);
    e.rewards.push_back(r.reward);
    e.terminations.push_back(r.terminated ? 1 : 0);
    e.truncations.push_back(r.truncated ? 1 : 0);
    ++steps_taken;
  };
  eval::run_episodes(env_id, policy, std::numeric_limits<int>::max(), first_seed, hooks);

  CollectedEpisodes out;
  std::int64_t kept = 0;
  for (Episode& e : episodes) {
    const std::int64_t need = transitions - kept;
    if (e.length() >= need) {
      if (e.length() > need) {
        const auto t = static_cast<std::size_t>(need);
        const std::size_t dim = e.observations.size() / (e.actions.size() + 1);
        e.observations.resize((t + 1) * dim);
        e.actions.resize(t);
        e.rewards.resize(t);
        e.terminations.resize(t);
        e.truncations.resize(t);
        // Only an episode's final step can terminate, so the kept last step is not terminal:
        // the data bootstraps from its next observation, as after a time limit.
        e.truncations.back() = 1;
        out.last_cut = true;
      }
      kept += e.length();
      out.episodes.push_back(std::move(e));
      break;
    }
    kept += e.length();
    out.episodes.push_back(std::move(e));
  }
  if (kept != transitions) {
    throw std::logic_error("collect_episodes: kept " + std::to_string(kept) + " of " +
                           std::to_string(transitions) + " transitions");
  }
  return out;
}

double episode_return(const Episode& episode) {
  return std::accumulate(episode.rewards.begin(), episode.rewards.end(), 0.0);
}

CollectionStats collection_stats(const CollectedEpisodes& collected) {
  CollectionStats s;
  s.episodes = static_cast<std::int64_t>(collected.episodes.size());
  s.cut_episodes = collected.last_cut ? 1 : 0;
  double total = 0;
  std::int64_t whole = 0;
  for (std::size_t i = 0; i < collected.episodes.size(); ++i) {
    s.transitions += collected.episodes[i].length();
    if (collected.last_cut && i + 1 == collected.episodes.size()) continue;
    total += episode_return(collected.episodes[i]);
    ++whole;
  }
  s.mean_return =
      whole > 0 ? total / static_cast<double>(whole) : std::numeric_limits<double>::quiet_NaN();
  return s;
}

}  // namespace gladius
