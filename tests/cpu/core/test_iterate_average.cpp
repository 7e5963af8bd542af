// Iterate averaging (a replica's average_q, docs/DESIGN.md section 12.5): the acting network of
// an averaging replica is the mean of Q after each iteration of the last closed window, training
// itself is unchanged, the average survives a save and restore mid-window, the settings reach
// TOML and the run record, and the option is refused where it does not apply.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/cql_config.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/optidice_config.hpp"
#include "gladius/tabular_mdp.hpp"
#include "host/core/config_json.hpp"
#include "host/core/trainer_support.hpp"
#include "tests/cpu/core/trained_parameters.hpp"

namespace gladius {
namespace {

using ::testing::HasSubstr;

constexpr int kWindow = 4;

Dataset small_dataset() {
  const TabularMdp mdp = TabularMdp::random(5, 3, 13, 0.1, 0.0);
  return flatten_episodes(sample_tabular_episodes(mdp, 200, 8, 5), 5, 3);
}

// Replica 0 acts with its last iterate, replica 1 (the same seed, so the same training) with
// the average.
OffGladiusConfig averaging_config() {
  OffGladiusConfig c;
  c.hidden = {16};
  c.batch = 64;
  c.xi_steps = 2;
  c.average_window = kWindow;
  ReplicaConfig plain{3, 1e-2f, 3e-2f, 0.5f};
  ReplicaConfig averaging = plain;
  averaging.average_q = true;
  c.replicas = {plain, averaging};
  return c;
}

double max_abs_difference(const std::vector<float>& a, const std::vector<double>& b) {
  double worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

TEST(IterateAverage, ActsWithTheWindowMeanWhileTrainingIsUnchanged) {
  const Dataset data = small_dataset();
  auto backend = make_cpu_backend(1);
  const OffGladiusConfig config = averaging_config();
  OffGladiusTrainer averaged(*backend, data, config);
  ASSERT_EQ(averaged.networks().front()->name, "q_average");  // the acting network

  // The same replica without averaging, one iteration at a time: Q after each iteration.
  OffGladiusConfig one = config;
  one.replicas = {config.replicas[0]};
  OffGladiusTrainer reference(*backend, data, one);
  ASSERT_EQ(reference.networks().size(), 2u);  // no averaging networks when nobody averages
  std::vector<std::vector<float>> q_after = {test::replica_params(*backend, reference, "q", 0)};
  for (int t = 1; t <= 10; ++t) {
    reference.train(1);
    q_after.push_back(test::replica_params(*backend, reference, "q", 0));
  }

  // Before the first window closes the averaging replica acts with its initial Q.
  averaged.train(3);
  EXPECT_EQ(test::replica_params(*backend, averaged, "q_average", 1), q_after[0]);
  EXPECT_EQ(test::replica_params(*backend, averaged, "q_average", 0), q_after[3]);

  // Iterations 5..8 form the last closed window at 10 (windows close at 4 and 8).
  averaged.train(7);
  std::vector<double> mean(q_after[0].size(), 0.0);
  for (int t = 5; t <= 8; ++t) {
    for (std::size_t i = 0; i < mean.size(); ++i) mean[i] += q_after[t][i] / double(kWindow);
  }
  const std::vector<float> acting = test::replica_params(*backend, averaged, "q_average", 1);
  double scale = 0;
  for (double v : mean) scale = std::max(scale, std::abs(v));
  EXPECT_LE(max_abs_difference(acting, mean), 1e-6 * scale);
  // The mean is not the last iterate, nor the first window's.
  std::vector<double> last(q_after[10].begin(), q_after[10].end());
  EXPECT_GT(max_abs_difference(acting, last), 1e-4 * scale);

  EXPECT_EQ(test::replica_params(*backend, averaged, "q_average", 0), q_after[10]);
  EXPECT_EQ(test::replica_params(*backend, averaged, "q", 0), q_after[10]);
  EXPECT_EQ(test::replica_params(*backend, averaged, "q", 1), q_after[10]);
  // What evaluation and `gladius q` read is the acting network.
  const std::vector<float> all = averaged.q_params();
  EXPECT_TRUE(std::equal(acting.begin(), acting.end(), all.begin() + acting.size()));
}

TEST(IterateAverage, RestoreMidWindowContinuesBitForBit) {
  const Dataset data = small_dataset();
  auto backend = make_cpu_backend(1);
  const OffGladiusConfig config = averaging_config();
  OffGladiusTrainer whole(*backend, data, config);
  whole.train(11);

  OffGladiusTrainer first(*backend, data, config);
  first.train(6);  // mid-window: the sum holds iterations 5 and 6
  const TrainerState state = first.save_state();
  OffGladiusTrainer resumed(*backend, data, config);
  resumed.restore_state(state);
  resumed.train(5);
  for (const char* network : {"q_average", "q", "xi", "q_sum"}) {
    for (int r = 0; r < 2; ++r) {
      EXPECT_EQ(test::replica_params(*backend, resumed, network, r),
                test::replica_params(*backend, whole, network, r))
          << network << " replica " << r;
    }
  }
  // A state without the averaging networks does not fit an averaging trainer.
  OffGladiusConfig plain = config;
  for (ReplicaConfig& r : plain.replicas) r.average_q = false;
  OffGladiusTrainer without(*backend, data, plain);
  OffGladiusTrainer again(*backend, data, config);
  EXPECT_THROW(again.restore_state(without.save_state()), std::invalid_argument);
}

TEST(IterateAverage, SettingsAreValidatedAndRecorded) {
  OffGladiusConfig c = averaging_config();
  c.average_window = 0;
  try {
    c.validate();
    ADD_FAILURE() << "average_window 0 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("average_window"));
  }
  CqlConfig cql;
  cql.common.replicas[0].average_q = true;
  OptiDiceConfig optidice;
  optidice.common.replicas[0].average_q = true;
  for (auto validate : {std::function<void()>([&] { cql.validate(); }),
                        std::function<void()>([&] { optidice.validate(); })}) {
    try {
      validate();
      ADD_FAILURE() << "a baseline accepted average_q";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("average_q"));
    }
  }

  const OffGladiusConfig recorded = config_from_json(config_to_json(averaging_config()));
  EXPECT_EQ(recorded.average_window, kWindow);
  EXPECT_FALSE(recorded.replicas[0].average_q);
  EXPECT_TRUE(recorded.replicas[1].average_q);

  const auto file = std::filesystem::temp_directory_path() / "gladius-average.toml";
  std::ofstream(file) << "average_window = 250\n[[replica]]\nseed = 1\n[[replica]]\nseed = 2\n"
                         "average_q = true\n";
  const OffGladiusConfig loaded = load_config_toml(file);
  EXPECT_EQ(loaded.average_window, 250);
  ASSERT_EQ(loaded.replicas.size(), 2u);
  EXPECT_FALSE(loaded.replicas[0].average_q);
  EXPECT_TRUE(loaded.replicas[1].average_q);
  std::ofstream(file) << "average_q = 1\n";
  EXPECT_THROW(load_config_toml(file), std::invalid_argument);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace gladius
