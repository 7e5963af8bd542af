#include "host/eval/episode_runner.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/envs.hpp"

namespace gladius::eval {

void run_episodes(std::string_view env_id, BatchPolicy& policy, int max_copies,
                  std::uint64_t first_seed, const EpisodeHooks& hooks) {
  const int copies = std::min(policy.num_slots(), max_copies);
  if (copies < 1) throw std::invalid_argument("run_episodes: needs at least one policy slot");
  // Auto-reset off: a copy whose episode ended is frozen by the VectorEnv until this loop
  // restarts it with its next episode's own seed (auto-reset would continue the old stream).
  VectorEnv envs(env_id, copies, /*auto_reset=*/false);
  const auto dim = static_cast<std::size_t>(envs.observation_dim());
  const auto n = static_cast<std::size_t>(policy.num_slots());
  std::vector<float> obs(n * dim, 0.0f);
  std::vector<std::uint8_t> active(n, 0);
  std::vector<std::int64_t> episode_of(n, -1);
  std::vector<int> actions(n, 0);
  std::int64_t next_episode = 0;

  auto start = [&](std::size_t i) {
    if (!hooks.may_start()) return false;
    const std::int64_t k = next_episode++;
    const std::uint64_t seed =
        hooks.seed_of ? hooks.seed_of(k) : first_seed + static_cast<std::uint64_t>(k);
    const std::vector<float> first = envs.env(static_cast<int>(i)).reset(seed);
    std::copy(first.begin(), first.end(), obs.begin() + static_cast<std::ptrdiff_t>(i * dim));
    policy.begin_episode(static_cast<int>(i), seed);
    episode_of[i] = k;
    active[i] = 1;
    if (hooks.on_start) hooks.on_start(k, std::span<const float>(first));
    return true;
  };
  bool any = false;
  for (std::size_t i = 0; i < static_cast<std::size_t>(copies); ++i) {
    if (start(i)) {
      any = true;
    } else {
      // A copy that never starts must still be stepable; it is reset, run and ignored.
      envs.env(static_cast<int>(i)).reset(first_seed);
    }
  }
  std::vector<float> previous(dim);
  while (any) {
    policy.act(obs, active, actions);
    const VectorEnv::Batch& batch =
        envs.step(std::span<const int>(actions.data(), static_cast<std::size_t>(copies)));
    any = false;
    for (std::size_t i = 0; i < static_cast<std::size_t>(copies); ++i) {
      if (!active[i]) continue;
      const auto row = static_cast<std::ptrdiff_t>(i * dim);
      std::copy(obs.begin() + row, obs.begin() + row + static_cast<std::ptrdiff_t>(dim),
                previous.begin());
      std::copy(batch.observations.begin() + row,
                batch.observations.begin() + row + static_cast<std::ptrdiff_t>(dim),
                obs.begin() + row);
      StepRecord record;
      record.episode = episode_of[i];
      record.observation = previous;
      record.action = actions[i];
      record.reward = batch.rewards[i];
      record.terminated = batch.terminated[i] != 0;
      record.truncated = batch.truncated[i] != 0;
      record.next_observation = std::span<const float>(obs.data() + row, dim);
      hooks.on_step(record);
      if (envs.episode_over(static_cast<int>(i))) {
        active[i] = 0;
        start(i);
      }
      any = any || active[i] != 0;
    }
  }
}

}  // namespace gladius::eval
