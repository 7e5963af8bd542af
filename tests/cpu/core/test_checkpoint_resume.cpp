// Every algorithm resumes exactly (docs/DESIGN.md section 7): N + M iterations in one go and N
// iterations, a checkpoint file, a fresh trainer restored from it and M more iterations give the
// same bits in every parameter, Adam moment and step count and in the metrics, though the
// checkpoint falls between two metric reads and (for CQL) between two target updates.
#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <memory>
#include <string>

#include "gladius/checkpoint.hpp"
#include "gladius/tabular_mdp.hpp"
#include "gladius/trainer.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;

Dataset small_dataset() {
  const TabularMdp mdp = TabularMdp::random(5, 3, 11, 0.1, 0.0);
  return flatten_episodes(sample_tabular_episodes(mdp, 40, 8, 5), 5, 3);
}

template <class Config>
Config shared_settings(Config c) {
  TrainerConfig& common = common_config(c);
  common.hidden = {8, 8};
  common.batch = 16;
  common.replicas = {ReplicaConfig{3, 1e-2f, 2e-2f, 0.5f}, ReplicaConfig{8, 2e-2f, 1e-2f, 1.0f}};
  return c;
}

// Every algorithm's config, with its own settings away from the defaults where they matter.
std::vector<AlgoConfig> configs() {
  OffGladiusConfig gladius;
  gladius.xi_steps = 3;
  gladius.schedule = StepSchedule::kInverseTime;  // the schedule reads the iteration counter
  gladius.schedule_c2 = 10.0f;
  CqlConfig cql;
  cql.alpha = 0.5f;
  cql.target_update_every = 3;
  OptiDiceConfig optidice;
  optidice.alpha = 0.5f;
  OffGladiusConfig normed = gladius;
  normed.layer_norm = true;  // the gains are parameters like any other
  return {shared_settings(AlgoConfig(gladius)), shared_settings(AlgoConfig(cql)),
          shared_settings(AlgoConfig(optidice)), shared_settings(AlgoConfig(normed))};
}

void expect_same_metrics(const TrainingMetrics& a, const TrainingMetrics& b) {
  EXPECT_EQ(a.iteration, b.iteration);
  EXPECT_EQ(a.descent_loss, b.descent_loss);
  EXPECT_EQ(a.ascent_loss, b.ascent_loss);
  EXPECT_EQ(a.mean_q, b.mean_q);
  EXPECT_EQ(a.td_term, b.td_term);
  EXPECT_EQ(a.debias_term, b.debias_term);
  EXPECT_EQ(a.negative_rows, b.negative_rows);
  EXPECT_EQ(a.max_abs_q, b.max_abs_q);
}

void expect_same_state(const TrainerState& a, const TrainerState& b) {
  EXPECT_EQ(a.iteration, b.iteration);
  EXPECT_EQ(a.replicas, b.replicas);
  ASSERT_EQ(a.networks.size(), b.networks.size());
  for (std::size_t i = 0; i < a.networks.size(); ++i) {
    const NetworkState &x = a.networks[i], &y = b.networks[i];
    SCOPED_TRACE("network " + x.name);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.optimized, y.optimized);
    EXPECT_EQ(x.adam_step, y.adam_step);
    EXPECT_EQ(x.params, y.params);
    EXPECT_EQ(x.adam_m, y.adam_m);
    EXPECT_EQ(x.adam_v, y.adam_v);
  }
  EXPECT_EQ(a.metric_sums, b.metric_sums);
}

TEST(CheckpointResume, EveryAlgorithmContinuesBitForBitFromAFile) {
  const Dataset data = small_dataset();
  const fs::path dir = fs::temp_directory_path() / ("gladius-resume-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  constexpr std::int64_t kN = 7, kM = 5;
  int index = 0;
  for (const AlgoConfig& config : configs()) {
    const std::string name = std::string(algo_name(algo_of(config))) + std::to_string(index++);
    SCOPED_TRACE(name);
    auto backend = make_cpu_backend(1);
    // The uninterrupted run reads its metrics once before N, as a log interval would.
    const std::unique_ptr<Trainer> whole = make_trainer(*backend, data, config);
    whole->train(2);
    const TrainingMetrics early = whole->read_metrics();
    whole->train(kN - 2 + kM);

    const std::unique_ptr<Trainer> first = make_trainer(*backend, data, config);
    first->train(2);
    expect_same_metrics(first->read_metrics(), early);
    first->train(kN - 2);
    const fs::path file = dir / (name + ".gckpt");
    save_checkpoint(file, make_checkpoint(*first));
    const Checkpoint loaded = load_checkpoint(file);
    EXPECT_EQ(loaded.algo(), algo_of(config));
    EXPECT_EQ(loaded.format_version, kCheckpointVersion);
    EXPECT_TRUE(loaded.not_resumable.empty());
    expect_same_state(loaded.state, first->save_state());

    const std::unique_ptr<Trainer> resumed = resume_trainer(*backend, data, loaded);
    EXPECT_EQ(resumed->iteration(), kN);
    resumed->train(kM);
    expect_same_state(resumed->save_state(), whole->save_state());
    expect_same_metrics(resumed->read_metrics(), whole->read_metrics());
    // And the acting network's outputs.
    std::vector<float> obs(static_cast<std::size_t>(data.obs_dim) * 3, 0.0f);
    obs[0] = obs[data.obs_dim + 1] = obs[2 * data.obs_dim + 2] = 1.0f;
    EXPECT_EQ(resumed->evaluate_q(1, obs, 3), whole->evaluate_q(1, obs, 3));
  }
  fs::remove_all(dir);
}

TEST(CheckpointResume, RestoreRefusesAMismatchBeforeChangingAnything) {
  const Dataset data = small_dataset();
  auto backend = make_cpu_backend(1);
  const AlgoConfig config = configs().front();
  const std::unique_ptr<Trainer> trainer = make_trainer(*backend, data, config);
  trainer->train(3);
  const TrainerState before = trainer->save_state();
  TrainerState other = before;
  other.networks[1].params.pop_back();
  EXPECT_THROW(trainer->restore_state(other), std::invalid_argument);
  other = before;
  other.replicas = 1;
  EXPECT_THROW(trainer->restore_state(other), std::invalid_argument);
  other = before;
  other.networks[0].spec.hidden = {4};
  EXPECT_THROW(trainer->restore_state(other), std::invalid_argument);
  other = before;
  other.networks[0].spec.layer_norm = true;
  EXPECT_THROW(trainer->restore_state(other), std::invalid_argument);
  expect_same_state(trainer->save_state(), before);
}

}  // namespace
}  // namespace gladius
