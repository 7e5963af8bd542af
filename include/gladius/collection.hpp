// Offline datasets collected the paper's way (Section 7): transitions of a behaviour policy,
// whole episodes, the last one cut short so the count is exact.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "gladius/dataset.hpp"
#include "gladius/evaluation.hpp"

namespace gladius {

// Runs `policy` in `env_id` until exactly `transitions` steps are recorded. Episode k starts
// from reset(first_seed + k) (and keys the policy's randomness by that seed), so the result
// depends on the seed only, not on policy.num_slots(). Episodes are returned in order; the last
// one is cut after the step that completes the count, and a cut episode is marked truncated on
// its last kept step (the time limit did not end it, the collection did). Throws
// std::invalid_argument when transitions < 1.
struct CollectedEpisodes {
  std::vector<Episode> episodes;
  bool last_cut = false;  // the last episode was cut short by the count
};
CollectedEpisodes collect_episodes(std::string_view env_id, BatchPolicy& policy,
                                   std::int64_t transitions, std::uint64_t first_seed);

double episode_return(const Episode& episode);

// Statistics of a collected part: returns of its whole episodes (a cut one excluded, since its
// return is partial).
struct CollectionStats {
  std::int64_t transitions = 0;
  std::int64_t episodes = 0;      // including a cut one
  std::int64_t cut_episodes = 0;  // 0 or 1
  double mean_return = 0;         // over whole episodes; NaN when none is whole
};
CollectionStats collection_stats(const CollectedEpisodes& collected);

}  // namespace gladius
