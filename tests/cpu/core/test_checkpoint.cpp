// Checkpoints round-trip bit-exactly, resume training exactly, and resolve to the latest file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "gladius/checkpoint.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/tabular_mdp.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;

struct Fixture {
  Dataset data;
  OffGladiusConfig config;
  Fixture() {
    const TabularMdp mdp = TabularMdp::random(5, 2, 9);
    data = flatten_episodes(sample_tabular_episodes(mdp, 40, 10, 3), 5, 2);
    config.hidden = {8};
    config.batch = 16;
    config.xi_steps = 2;
    config.replicas = {ReplicaConfig{3, 1e-3f, 2e-3f, 0.5f}, ReplicaConfig{4, 2e-3f, 1e-3f, 1.0f}};
  }
};

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("gladius-ckpt-" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(Checkpoint, RoundTripAndExactResume) {
  const Fixture f;
  auto backend = make_cpu_backend(1);
  OffGladiusTrainer trainer(*backend, f.data, f.config);
  trainer.train(7);
  const fs::path dir = scratch("roundtrip");
  save_checkpoint(dir / "checkpoint-7.gckpt", make_checkpoint(trainer));
  const Checkpoint c = load_checkpoint(resolve_checkpoint(dir));
  EXPECT_EQ(c.iteration(), 7);
  EXPECT_EQ(c.acting_network().spec, trainer.q_layout().spec());
  EXPECT_EQ(c.common().replicas, f.config.replicas);
  ASSERT_EQ(c.replicas(), 2);
  EXPECT_EQ(c.state.network("q").replica_params(1), trainer.state(1).q_params);
  const NetworkState& xi = c.state.network("xi");
  EXPECT_EQ(std::vector<float>(xi.adam_v.begin(), xi.adam_v.begin() + xi.stride()),
            trainer.state(0).xi_adam_v);

  // Continuing the original and a restored copy gives the same bits.
  OffGladiusTrainer resumed(*backend, f.data, std::get<OffGladiusConfig>(c.config));
  restore_checkpoint(resumed, c);
  trainer.train(5);
  resumed.train(5);
  for (int r = 0; r < 2; ++r) {
    EXPECT_EQ(trainer.state(r).q_params, resumed.state(r).q_params);
    EXPECT_EQ(trainer.state(r).xi_params, resumed.state(r).xi_params);
  }
  fs::remove_all(dir);
}

TEST(Checkpoint, ResolvesTheLatestAndRefusesDamage) {
  const Fixture f;
  auto backend = make_cpu_backend(1);
  OffGladiusTrainer trainer(*backend, f.data, f.config);
  const fs::path dir = scratch("latest");
  for (int it : {2, 10, 9})
    save_checkpoint(dir / ("checkpoint-" + std::to_string(it) + ".gckpt"),
                    make_checkpoint(trainer));
  EXPECT_EQ(resolve_checkpoint(dir).filename(), "checkpoint-10.gckpt");
  EXPECT_EQ(resolve_checkpoint(dir / "checkpoint-2.gckpt").filename(), "checkpoint-2.gckpt");
  EXPECT_THROW(resolve_checkpoint(dir / "nope"), std::runtime_error);
  {
    std::fstream file(dir / "checkpoint-9.gckpt", std::ios::in | std::ios::out | std::ios::binary);
    file.seekp(4);
    file.put('X');  // inside the magic
  }
  try {
    load_checkpoint(dir / "checkpoint-9.gckpt");
    FAIL() << "a damaged checkpoint loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("checkpoint-9.gckpt"));
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace gladius
