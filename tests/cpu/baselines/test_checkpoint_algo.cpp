// The checkpoint's "algo" key: absent means off-gladius (files written before the baselines
// load unchanged), and a CQL checkpoint round-trips its algorithm and settings.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "gladius/backend.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/cql_trainer.hpp"
#include "gladius/tabular_mdp.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;

fs::path scratch_file(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "gladius_checkpoint_algo_test";
  fs::create_directories(dir);
  return dir / name;
}

Dataset tiny_dataset() {
  const TabularMdp mdp = TabularMdp::random(4, 2, 3, 0.1, 0.0);
  return flatten_episodes(sample_tabular_episodes(mdp, 20, 6, 4), 4, 2);
}

TEST(CheckpointAlgo, MissingKeyMeansOffGladius) {
  Checkpoint c;
  c.q_spec = MlpSpec{4, {}, 2};
  c.xi_spec = c.q_spec;
  const std::size_t stride = MlpLayout(c.q_spec).stride();
  ReplicaState r;
  r.q_params = r.q_adam_m = r.q_adam_v = std::vector<float>(stride, 0.5f);
  r.xi_params = r.xi_adam_m = r.xi_adam_v = std::vector<float>(stride, 0.25f);
  c.replicas = {r};
  const fs::path file = scratch_file("off-gladius.gckpt");
  save_checkpoint(file, c);
  const Checkpoint loaded = load_checkpoint(file);
  EXPECT_EQ(loaded.algo, "off-gladius");
  EXPECT_EQ(loaded.algo_settings, "");
  fs::remove(file);
}

TEST(CheckpointAlgo, CqlCheckpointRoundTrips) {
  auto backend = make_cpu_backend(1);
  CqlConfig config;
  config.common.hidden = {8};
  config.common.batch = 32;
  config.alpha = 2.5f;
  config.target_update_every = 3;
  CqlTrainer trainer(*backend, tiny_dataset(), config);
  trainer.train(5);  // one target update at iteration 3: target != Q afterwards
  const Checkpoint c = make_checkpoint(trainer);
  const fs::path file = scratch_file("cql.gckpt");
  save_checkpoint(file, c);
  const Checkpoint loaded = load_checkpoint(file);
  EXPECT_EQ(loaded.algo, "cql");
  const auto settings = nlohmann::json::parse(loaded.algo_settings);
  EXPECT_FLOAT_EQ(settings.at("alpha").get<float>(), 2.5f);
  EXPECT_EQ(settings.at("target_update_every").get<std::int64_t>(), 3);
  EXPECT_EQ(loaded.iteration, 5);
  ASSERT_EQ(loaded.replicas.size(), 1u);
  EXPECT_EQ(loaded.replicas[0].q_params, trainer.state(0).q_params);
  EXPECT_NE(loaded.replicas[0].xi_params, loaded.replicas[0].q_params);

  // Restoring into a fresh trainer reproduces the state, target network included.
  CqlTrainer resumed(*backend, tiny_dataset(), config);
  resumed.restore(0, loaded.replicas[0]);
  resumed.set_iteration(loaded.iteration);
  EXPECT_EQ(resumed.state(0).xi_params, loaded.replicas[0].xi_params);
  fs::remove(file);
}

}  // namespace
}  // namespace gladius
