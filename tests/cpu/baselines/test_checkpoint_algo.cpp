// The checkpoint's "algo" key and version 1 files: absent "algo" means off-gladius (files
// written before the baselines load unchanged), a CQL checkpoint round-trips its algorithm and
// settings, and version 1 files (networks in a q and an xi slot) still load: Off-GLADIUS and
// CQL ones resume exactly, OptiDICE ones (no w network) evaluate and refuse to resume by name.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "gladius/backend.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/cql_trainer.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/optidice_trainer.hpp"
#include "gladius/tabular_mdp.hpp"
#include "host/core/binary_file_format.hpp"
#include "host/core/config_json.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

fs::path scratch_file(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "gladius_checkpoint_algo_test";
  fs::create_directories(dir);
  return dir / name;
}

Dataset tiny_dataset() {
  const TabularMdp mdp = TabularMdp::random(4, 2, 3, 0.1, 0.0);
  return flatten_episodes(sample_tabular_episodes(mdp, 20, 6, 4), 4, 2);
}

// A checkpoint file as format version 1 wrote it: the first two networks of one replica in the
// q and xi slots, each with params, Adam m and Adam v, and the config as Off-GLADIUS's JSON.
void write_version1(const fs::path& file, const nlohmann::json& extra_header, const MlpSpec& q_spec,
                    const MlpSpec& xi_spec, const OffGladiusConfig& config, std::int64_t iteration,
                    const ReplicaState& s) {
  nlohmann::json header = {{"format", "gladius-checkpoint"},
                           {"q_spec", mlp_spec_to_json(q_spec)},
                           {"xi_spec", mlp_spec_to_json(xi_spec)},
                           {"config", config_to_json(config)},
                           {"iteration", iteration},
                           {"replicas", 1},
                           {"q_stride", MlpLayout(q_spec).stride()},
                           {"xi_stride", MlpLayout(xi_spec).stride()}};
  header.update(extra_header);
  const std::string text = header.dump();
  std::string out = "GLADCKPT";
  append_bytes(out, std::uint32_t{1});
  append_bytes(out, static_cast<std::uint64_t>(text.size()));
  out += text;
  for (const std::vector<float>* section :
       {&s.q_params, &s.q_adam_m, &s.q_adam_v, &s.xi_params, &s.xi_adam_m, &s.xi_adam_v}) {
    out.append(reinterpret_cast<const char*>(section->data()), section->size() * sizeof(float));
  }
  append_bytes(out, fnv1a64(out.data(), out.size()));
  std::ofstream(file, std::ios::binary | std::ios::trunc) << out;
}

TEST(CheckpointAlgo, MissingKeyMeansOffGladius) {
  const MlpSpec spec{4, {}, 2};
  const std::size_t stride = MlpLayout(spec).stride();
  ReplicaState r;
  r.q_params = r.q_adam_m = r.q_adam_v = std::vector<float>(stride, 0.5f);
  r.xi_params = r.xi_adam_m = r.xi_adam_v = std::vector<float>(stride, 0.25f);
  OffGladiusConfig config;
  config.hidden = {};
  const fs::path file = scratch_file("off-gladius.gckpt");
  write_version1(file, nlohmann::json::object(), spec, spec, config, 3, r);
  const Checkpoint loaded = load_checkpoint(file);
  EXPECT_EQ(loaded.algo(), Algo::kOffGladius);
  EXPECT_TRUE(std::holds_alternative<OffGladiusConfig>(loaded.config));  // no baseline settings
  EXPECT_EQ(loaded.format_version, 1u);
  EXPECT_EQ(loaded.state.network("q").params, r.q_params);
  EXPECT_EQ(loaded.state.network("xi").adam_v, r.xi_adam_v);
  // Version 1 stored no Adam step counts: they follow from the iteration.
  EXPECT_EQ(loaded.state.network("q").adam_step, 3);
  EXPECT_EQ(loaded.state.network("xi").adam_step, 3 * config.xi_steps);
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
  EXPECT_EQ(loaded.algo(), Algo::kCql);
  const CqlConfig& settings = std::get<CqlConfig>(loaded.config);
  EXPECT_FLOAT_EQ(settings.alpha, 2.5f);
  EXPECT_EQ(settings.target_update_every, 3);
  EXPECT_EQ(loaded.iteration(), 5);
  ASSERT_EQ(loaded.replicas(), 1);
  EXPECT_EQ(loaded.state.network("q").params, trainer.state(0).q_params);
  EXPECT_NE(loaded.state.network("target").params, loaded.state.network("q").params);
  EXPECT_FALSE(loaded.state.network("target").optimized);

  // Restoring into a fresh trainer reproduces the state, target network included.
  CqlTrainer resumed(*backend, tiny_dataset(), config);
  restore_checkpoint(resumed, loaded);
  EXPECT_EQ(resumed.state(0).xi_params, loaded.state.network("target").params);
  fs::remove(file);
}

TEST(CheckpointAlgo, Version1CqlAndOffGladiusFilesResumeExactly) {
  auto backend = make_cpu_backend(1);
  const Dataset data = tiny_dataset();
  {
    OffGladiusConfig config;
    config.hidden = {8};
    config.batch = 16;
    config.xi_steps = 2;
    OffGladiusTrainer trainer(*backend, data, config);
    trainer.train(4);
    (void)trainer.read_metrics();  // version 1 held no metric sums: resume after a read
    const fs::path file = scratch_file("v1-off-gladius.gckpt");
    write_version1(file, nlohmann::json::object(), trainer.q_layout().spec(),
                   trainer.xi_layout().spec(), config, 4, trainer.state(0));
    const std::unique_ptr<Trainer> resumed = resume_trainer(*backend, data, load_checkpoint(file));
    trainer.train(3);
    resumed->train(3);
    EXPECT_EQ(resumed->state(0).q_params, trainer.state(0).q_params);
    EXPECT_EQ(resumed->state(0).xi_adam_v, trainer.state(0).xi_adam_v);
    fs::remove(file);
  }
  {
    CqlConfig config;
    config.common.hidden = {8};
    config.common.batch = 16;
    config.target_update_every = 3;
    CqlTrainer trainer(*backend, data, config);
    trainer.train(4);
    (void)trainer.read_metrics();
    const fs::path file = scratch_file("v1-cql.gckpt");
    OffGladiusConfig as_written;  // version 1 wrote the shared settings in Off-GLADIUS's form
    static_cast<TrainerConfig&>(as_written) = config.common;
    write_version1(
        file, {{"algo", "cql"}, {"algo_settings", {{"alpha", 1.0}, {"target_update_every", 3}}}},
        trainer.q_layout().spec(), trainer.q_layout().spec(), as_written, 4, trainer.state(0));
    const std::unique_ptr<Trainer> resumed = resume_trainer(*backend, data, load_checkpoint(file));
    trainer.train(4);  // past the target update at 6
    resumed->train(4);
    EXPECT_EQ(resumed->state(0).q_params, trainer.state(0).q_params);
    EXPECT_EQ(resumed->state(0).xi_params, trainer.state(0).xi_params);
    fs::remove(file);
  }
}

TEST(CheckpointAlgo, AVersion1OptiDiceFileEvaluatesButRefusesToResume) {
  auto backend = make_cpu_backend(1);
  const Dataset data = tiny_dataset();
  OptiDiceConfig config;
  config.common.hidden = {8};
  config.common.batch = 16;
  OptiDiceTrainer trainer(*backend, data, config);
  trainer.train(2);
  OffGladiusConfig as_written;
  static_cast<TrainerConfig&>(as_written) = config.common;
  const fs::path file = scratch_file("v1-optidice.gckpt");
  write_version1(file, {{"algo", "optidice"}, {"algo_settings", {{"alpha", 1.0}}}},
                 trainer.q_layout().spec(), trainer.nu_layout().spec(), as_written, 2,
                 trainer.state(0));
  const Checkpoint c = load_checkpoint(file);
  EXPECT_EQ(c.acting_network().name, "policy");
  EXPECT_EQ(c.acting_network().params, trainer.state(0).q_params);
  EXPECT_EQ(c.state.network("nu").spec.output_dim, 1);
  try {
    (void)resume_trainer(*backend, data, c);
    ADD_FAILURE() << "a version 1 OptiDICE checkpoint resumed";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(),
                AllOf(HasSubstr("version 1"), HasSubstr("w network"), HasSubstr("cannot resume")));
  }
  fs::remove(file);
}

TEST(CheckpointAlgo, AnUnknownVersionNamesTheVersionFoundAndThoseRead) {
  const MlpSpec spec{4, {}, 2};
  const std::size_t stride = MlpLayout(spec).stride();
  ReplicaState r;
  r.q_params = r.q_adam_m = r.q_adam_v = r.xi_params = r.xi_adam_m = r.xi_adam_v =
      std::vector<float>(stride, 0.0f);
  const fs::path file = scratch_file("v9.gckpt");
  write_version1(file, nlohmann::json::object(), spec, spec, OffGladiusConfig{}, 0, r);
  {
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(8);
    const std::uint32_t nine = 9;
    f.write(reinterpret_cast<const char*>(&nine), sizeof(nine));
  }
  try {
    (void)load_checkpoint(file);
    ADD_FAILURE() << "a version 9 checkpoint loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("v9.gckpt"), HasSubstr("format version 9"),
                                HasSubstr("reads versions 1 to 2")));
  }
  fs::remove(file);
}

TEST(CheckpointAlgo, AStateOfAnotherAlgorithmIsRefusedByName) {
  auto backend = make_cpu_backend(1);
  const Dataset data = tiny_dataset();
  CqlConfig cql;
  cql.common.hidden = {8};
  cql.common.batch = 16;
  CqlTrainer trainer(*backend, data, cql);
  OffGladiusConfig gladius_config;
  gladius_config.hidden = {8};
  gladius_config.batch = 16;
  OffGladiusTrainer other(*backend, data, gladius_config);
  try {
    restore_checkpoint(other, make_checkpoint(trainer));
    ADD_FAILURE() << "a CQL checkpoint restored into Off-GLADIUS";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("cql"), HasSubstr("off-gladius")));
  }
  // The state alone names the network it lacks.
  try {
    other.restore_state(trainer.save_state());
    ADD_FAILURE() << "a CQL state restored into Off-GLADIUS";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("'target'"));
  }
}

}  // namespace
}  // namespace gladius
