// The return-to-go warm start (OffGladiusConfig::mc_warm_start, docs/DESIGN.md section 12.7):
// the discounted return-to-go of a dataset, the warm-start descent step as the gradient of the
// squared regression error (float64 central differences), Q fitted to the return-to-go of every
// (s, a), xi stepping as without the warm start, a resume inside the warm start that continues
// bit for bit, and the setting in TOML, JSON records and validation.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/return_to_go.hpp"
#include "gladius/tabular_mdp.hpp"
#include "host/core/config_json.hpp"
#include "host/core/trainer_support.hpp"
#include "host/cpu/soft_bellman_reference.hpp"
#include "tests/cpu/core/test_support.hpp"
#include "tests/cpu/core/trained_parameters.hpp"

namespace gladius {
namespace {

using ::testing::HasSubstr;

// One-dimensional observations; each row (s, r, s', terminated, truncated).
Dataset rows_dataset(const std::vector<std::tuple<float, float, float, int, int>>& rows) {
  Dataset d;
  d.obs_dim = 1;
  d.num_actions = 2;
  for (const auto& [s, r, next, term, trunc] : rows) {
    d.obs.push_back(s);
    d.next_obs.push_back(next);
    d.action.push_back(0);
    d.reward.push_back(r);
    d.terminated.push_back(static_cast<std::uint8_t>(term));
    d.truncated.push_back(static_cast<std::uint8_t>(trunc));
  }
  return d;
}

TEST(ReturnToGo, SumsDiscountedRewardsWithinEachEpisode) {
  // Episode 1 terminates after 3 steps, episode 2 is truncated after 2, episode 3 is cut by the
  // end of the data, and rows 6 and 7 do not join (row 6's s' is not row 7's s).
  const Dataset d = rows_dataset({{0, 1, 1, 0, 0},
                                  {1, 2, 2, 0, 0},
                                  {2, 3, 3, 1, 0},
                                  {10, 4, 11, 0, 0},
                                  {11, 5, 12, 0, 1},
                                  {20, 6, 21, 0, 0},
                                  {21, 7, 99, 0, 0},
                                  {30, 8, 31, 0, 0}});
  const std::vector<float> g = discounted_return_to_go(d, 0.5f);
  const std::vector<float> expected = {
      1 + 0.5f * (2 + 0.5f * 3), 2 + 0.5f * 3, 3, 4 + 0.5f * 5, 5, 6 + 0.5f * 7, 7, 8};
  EXPECT_EQ(g, expected);
  // gamma 0: the reward itself; gamma 1: the undiscounted sum.
  EXPECT_EQ(discounted_return_to_go(d, 0.0f), d.reward);
  EXPECT_EQ(discounted_return_to_go(d, 1.0f).front(), 6.0f);
}

TEST(ReturnToGo, RefusesABadDiscountOrArraysOfDifferentSizes) {
  Dataset d = rows_dataset({{0, 1, 1, 1, 0}});
  for (float gamma : {-0.1f, 1.5f, std::nanf("")}) {
    EXPECT_THROW(discounted_return_to_go(d, gamma), std::invalid_argument) << gamma;
  }
  d.reward.push_back(2);
  try {
    discounted_return_to_go(d, 0.9f);
    ADD_FAILURE() << "a reward array longer than the actions was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("disagree in size"));
  }
}

// The warm-start step is the descent step with gamma 0 on rewards G: its output gradient must be
// that of mean_i (G_i - Q(s_i)[a_i])^2 (written out here, not through descent_row), with nothing
// through Q(s'), whatever xi holds and whatever the terminal flags are.
TEST(McWarmStart, DescentWithGammaZeroIsTheGradientOfTheSquaredRegressionError) {
  const int batch = 7, actions = 3;
  std::vector<double> q = test::random_vector<double>(2 * batch * actions, 5, -3.0, 3.0);
  const std::vector<double> xi = test::random_vector<double>(batch * actions, 6, -3.0, 3.0);
  const std::vector<double> g = test::random_vector<double>(batch, 7, -10.0, 10.0);
  const std::vector<double> mask = {1, 0, 1, 1, 0, 1, 1};
  const std::vector<std::int32_t> action = {0, 2, 1, 1, 0, 2, 2};
  auto regression = [&] {
    double sum = 0;
    for (int i = 0; i < batch; ++i) {
      const double e = g[i] - q[static_cast<std::size_t>(i * actions + action[i])];
      sum += e * e;
    }
    return sum / batch;
  };
  std::vector<double> grad(q.size());
  const auto result = cpu::descent_batch<double>(batch, actions, 0.0, 0.7, q.data(), xi.data(),
                                                 action.data(), g.data(), mask.data(), grad.data());
  EXPECT_NEAR(result.loss, regression(), 1e-12);
  EXPECT_EQ(result.debias, 0.0);
  for (std::size_t k = 0; k < q.size(); ++k) {
    const double fd = test::central_difference(regression, q[k], 1e-6);
    ASSERT_LT(test::relative_error(grad[k], fd, 1e-3), 1e-6) << "q entry " << k;
  }
  for (std::size_t k = batch * actions; k < grad.size(); ++k) EXPECT_EQ(grad[k], 0.0) << k;
}

Dataset tabular_dataset() {
  const TabularMdp mdp = TabularMdp::random(5, 3, 13, 0.1, 0.0);
  return flatten_episodes(sample_tabular_episodes(mdp, 300, 8, 5), 5, 3);
}

OffGladiusConfig warm_config(std::int64_t warm) {
  OffGladiusConfig c;
  c.hidden = {32};
  c.batch = 128;
  c.xi_steps = 2;
  c.gamma = 0.9f;
  c.mc_warm_start = warm;
  c.replicas = {ReplicaConfig{3, 3e-3f, 3e-2f, 0.5f}, ReplicaConfig{4, 3e-3f, 3e-2f, 0.5f}};
  return c;
}

int state_of(const Dataset& d, std::size_t row) {
  const float* o = d.obs.data() + row * static_cast<std::size_t>(d.obs_dim);
  return static_cast<int>(std::max_element(o, o + d.obs_dim) - o);
}

TEST(McWarmStart, FitsQToTheMeanReturnToGoOfEveryStateAction) {
  const Dataset data = tabular_dataset();
  const std::vector<float> g = discounted_return_to_go(data, 0.9f);
  // What least squares on one-hot states converges to: the mean G of each (s, a).
  std::map<std::pair<int, int>, std::pair<double, int>> sums;
  for (std::size_t i = 0; i < g.size(); ++i) {
    auto& [sum, count] = sums[{state_of(data, i), data.action[i]}];
    sum += g[i];
    ++count;
  }
  double lo = 1e30, hi = -1e30;
  for (const auto& [key, v] : sums) {
    lo = std::min(lo, v.first / v.second);
    hi = std::max(hi, v.first / v.second);
  }
  ASSERT_GT(hi - lo, 1.0);  // a target with shape, not a constant
  const double tolerance = 0.03 * (hi - lo);

  // The same test against the one-step target r would fail: the return-to-go is not the reward.
  double reward_gap = 0;
  {
    std::map<std::pair<int, int>, std::pair<double, int>> rewards;
    for (std::size_t i = 0; i < g.size(); ++i) {
      auto& [sum, count] = rewards[{state_of(data, i), data.action[i]}];
      sum += data.reward[i];
      ++count;
    }
    for (const auto& [key, v] : rewards) {
      const auto& [g_sum, g_count] = sums.at(key);
      reward_gap = std::max(reward_gap, std::abs(v.first / v.second - g_sum / g_count));
    }
  }
  ASSERT_GT(reward_gap, 4 * tolerance);

  auto backend = make_cpu_backend(1);
  OffGladiusConfig config = warm_config(4000);
  for (ReplicaConfig& r : config.replicas) r.lr_decay = 1e-3f;  // settle the SGD noise
  OffGladiusTrainer trainer(*backend, data, config);
  trainer.train(4000);
  const TrainingMetrics m = trainer.read_metrics();
  for (int r = 0; r < trainer.replicas(); ++r) {
    EXPECT_EQ(m.debias_term[r], 0.0) << "the warm start has no bias correction";
    EXPECT_NEAR(m.descent_loss[r], m.td_term[r], 1e-6 * m.td_term[r]);
    double worst = 0;
    for (int s = 0; s < 5; ++s) {
      const std::vector<float> q = trainer.evaluate_q(r, one_hot(s, 5), 1);
      for (int a = 0; a < 3; ++a) {
        const auto it = sums.find({s, a});
        if (it == sums.end()) continue;
        worst = std::max(worst, std::abs(q[a] - it->second.first / it->second.second));
      }
    }
    EXPECT_LT(worst, tolerance) << "replica " << r;
  }
}

TEST(McWarmStart, ChangesOnlyTheDescentStepAndEndsAtItsIteration) {
  const Dataset data = tabular_dataset();
  auto backend = make_cpu_backend(1);
  OffGladiusTrainer warm(*backend, data, warm_config(3));
  OffGladiusTrainer plain(*backend, data, warm_config(0));
  // The first iteration's xi steps read the initial Q of both: the same xi, another Q.
  warm.train(1);
  plain.train(1);
  EXPECT_EQ(test::network_params(*backend, warm, "xi"),
            test::network_params(*backend, plain, "xi"));
  EXPECT_NE(test::network_params(*backend, warm, "q"), test::network_params(*backend, plain, "q"));
  // After the warm start the run descends the Bellman loss again: the bias correction is back.
  warm.train(2);
  EXPECT_EQ(warm.read_metrics().debias_term[0], 0.0);
  warm.train(5);
  EXPECT_GT(warm.read_metrics().debias_term[0], 0.0);
}

TEST(McWarmStart, AResumeInsideTheWarmStartContinuesBitForBit) {
  const Dataset data = tabular_dataset();
  auto backend = make_cpu_backend(1);
  const OffGladiusConfig config = warm_config(5);
  OffGladiusTrainer uninterrupted(*backend, data, config);
  uninterrupted.train(9);
  OffGladiusTrainer first(*backend, data, config);
  first.train(3);
  const TrainerState state = first.save_state();
  OffGladiusTrainer resumed(*backend, data, config);
  resumed.restore_state(state);
  resumed.train(6);
  for (const char* name : {"q", "xi"}) {
    EXPECT_EQ(test::network_params(*backend, resumed, name),
              test::network_params(*backend, uninterrupted, name))
        << name;
  }
}

TEST(McWarmStart, IsReadFromTomlRecordedInJsonAndValidated) {
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / "gladius_mc_warm_start.toml";
  std::ofstream(file) << "mc_warm_start = 2500\n";
  EXPECT_EQ(load_config_toml(file).mc_warm_start, 2500);
  std::ofstream(file) << "mc_warm_start = -1\n";
  EXPECT_THROW(load_config_toml(file), std::invalid_argument);
  std::filesystem::remove(file);

  OffGladiusConfig c = warm_config(1234);
  nlohmann::json j = config_to_json(c);
  EXPECT_EQ(j.at("mc_warm_start"), 1234);
  EXPECT_EQ(config_from_json(j).mc_warm_start, 1234);
  j.erase("mc_warm_start");  // a record from before the option: no warm start
  EXPECT_EQ(config_from_json(j).mc_warm_start, 0);

  c.mc_warm_start = -5;
  try {
    c.validate();
    ADD_FAILURE() << "mc_warm_start -5 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("mc_warm_start"));
  }
}

}  // namespace
}  // namespace gladius
