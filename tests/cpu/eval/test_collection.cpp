// Collection: exact counts, whole episodes with only the last cut (and marked truncated),
// determinism independent of batching, and the mixed dataset of `gladius collect` on disk.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "eval_test_support.hpp"
#include "gladius/collection.hpp"
#include "gladius/dataset.hpp"
#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"

namespace gladius {
namespace {

CollectedEpisodes collect(const char* env, const char* spec, std::int64_t n, std::uint64_t seed,
                          int slots) {
  auto policy = make_batch_policy(spec, env, slots);
  return collect_episodes(env, *policy, n, seed);
}

TEST(Collection, WritesExactlyTheRequestedCountOfWholeEpisodes) {
  for (const std::int64_t n : {1, 57, 1000, 2345}) {
    SCOPED_TRACE(n);
    const CollectedEpisodes c = collect("CartPole-v1", "random", n, 3, 8);
    std::int64_t total = 0;
    for (std::size_t i = 0; i < c.episodes.size(); ++i) {
      const Episode& e = c.episodes[i];
      total += e.length();
      ASSERT_EQ(e.observations.size(), static_cast<std::size_t>(e.length() + 1) * 4);
      const bool last = i + 1 == c.episodes.size();
      if (!last || !c.last_cut) {
        // A whole CartPole episode under a random policy ends by termination.
        EXPECT_TRUE(e.terminations.back() || e.truncations.back()) << "episode " << i;
      }
      for (std::int64_t t = 0; t + 1 < e.length(); ++t) {
        ASSERT_FALSE(e.terminations[t] || e.truncations[t]) << "episode " << i << " step " << t;
      }
    }
    EXPECT_EQ(total, n);
    if (c.last_cut) {
      EXPECT_EQ(c.episodes.back().truncations.back(), 1);
      EXPECT_EQ(c.episodes.back().terminations.back(), 0);
    }
  }
}

TEST(Collection, DependsOnTheSeedOnlyNotOnTheBatching) {
  const CollectedEpisodes a = collect("Acrobot-v1", "heuristic:0.3", 3000, 9, 1);
  const CollectedEpisodes b = collect("Acrobot-v1", "heuristic:0.3", 3000, 9, 16);
  ASSERT_EQ(a.episodes.size(), b.episodes.size());
  for (std::size_t i = 0; i < a.episodes.size(); ++i) {
    EXPECT_EQ(a.episodes[i].observations, b.episodes[i].observations) << i;
    EXPECT_EQ(a.episodes[i].actions, b.episodes[i].actions) << i;
    EXPECT_EQ(a.episodes[i].rewards, b.episodes[i].rewards) << i;
  }
  // Episode k starts from reset(seed + k): the first observations are the environment's.
  auto env = make_env("Acrobot-v1");
  const std::vector<float> first = env->reset(10);
  EXPECT_EQ(std::vector<float>(a.episodes[1].observations.begin(),
                               a.episodes[1].observations.begin() + 6),
            first);
}

TEST(Collection, StatisticsLeaveTheCutEpisodeOut) {
  const CollectedEpisodes c = collect("CartPole-v1", "heuristic", 1200, 0, 4);
  const CollectionStats s = collection_stats(c);
  EXPECT_EQ(s.transitions, 1200);
  EXPECT_EQ(s.episodes, 3);  // two whole 500-step episodes and 200 steps of a third
  EXPECT_EQ(s.cut_episodes, 1);
  EXPECT_DOUBLE_EQ(s.mean_return, 500.0);
  EXPECT_DOUBLE_EQ(episode_return(c.episodes.back()), 200.0);
  EXPECT_THROW(collect("CartPole-v1", "random", 0, 0, 1), std::invalid_argument);
}

TEST(Collection, CollectCommandWritesTheMixedDatasetMinariReads) {
  const auto dir = test::scratch_dir();
  const auto out = dir / "lunar";
  const auto r = test::run_cli(
      "collect --env LunarLander-v3 --behavior heuristic:0.3 "
      "--transitions 1700 --random-transitions 800 --seed 5 --out '" +
          out.string() + "'",
      dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("mean return"), std::string::npos) << r.out;
  MinariMetadata meta;
  const Dataset data = load_minari(out, &meta);
  EXPECT_EQ(data.size(), 2500);
  EXPECT_EQ(meta.total_steps, 2500);
  EXPECT_EQ(meta.env_id, "LunarLander-v3");
  EXPECT_EQ(data.obs_dim, 8);
  EXPECT_EQ(data.num_actions, 4);
  const auto record = nlohmann::json::parse(test::read_text(out / "collection.json"));
  ASSERT_EQ(record.at("parts").size(), 2u);
  EXPECT_EQ(record["parts"][0]["transitions"], 1700);
  EXPECT_EQ(record["parts"][1]["transitions"], 800);
  EXPECT_EQ(record["parts"][1]["policy"], "random");
  EXPECT_NEAR(record["mean_episode_return"].get<double>(), meta.mean_episode_return, 1e-6);
  // The behaviour part comes first and is the same as collecting it directly.
  const CollectedEpisodes behaviour = collect("LunarLander-v3", "heuristic:0.3", 1700, 5, 3);
  EXPECT_EQ(std::vector<float>(data.obs.begin(), data.obs.begin() + 8),
            std::vector<float>(behaviour.episodes[0].observations.begin(),
                               behaviour.episodes[0].observations.begin() + 8));
  EXPECT_EQ(record["parts"][1]["first_seed"], 5 + behaviour.episodes.size());

  // A second collection into the same folder is refused rather than mixed in.
  const auto again =
      test::run_cli("collect --env LunarLander-v3 --behavior random --transitions 10 --out '" +
                        out.string() + "'",
                    dir);
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
}

}  // namespace
}  // namespace gladius
