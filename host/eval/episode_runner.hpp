// Runs numbered episodes of a BatchPolicy on the copies of a VectorEnv, each copy taking the
// next episode as soon as its last one ends, so all copies stay busy and every act() batches
// as many observations as there are episodes in flight.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string_view>

#include "gladius/evaluation.hpp"

namespace gladius::eval {

struct StepRecord {
  std::int64_t episode = 0;            // episode number k (reset seed first_seed + k)
  std::span<const float> observation;  // s_t
  int action = 0;
  double reward = 0;
  bool terminated = false;
  bool truncated = false;
  std::span<const float> next_observation;  // s_{t+1} (the final one when the episode ended)
};

struct EpisodeHooks {
  // Asked before each new episode is started; false leaves the copy idle for good.
  std::function<bool()> may_start;
  // Called with each episode's first observation.
  std::function<void(std::int64_t episode, std::span<const float> observation)> on_start;
  std::function<void(const StepRecord&)> on_step;
  // Episode k's reset seed; unset: first_seed + k.
  std::function<std::uint64_t(std::int64_t episode)> seed_of;
};

// Episode k starts from reset(seed) and policy.begin_episode(slot, seed), seed = first_seed + k
// (or hooks.seed_of(k)). The first episodes go to copies 0, 1, ... in order.
// Runs min(policy.num_slots(), max_copies) copies until no episode is running.
void run_episodes(std::string_view env_id, BatchPolicy& policy, int max_copies,
                  std::uint64_t first_seed, const EpisodeHooks& hooks);

}  // namespace gladius::eval
