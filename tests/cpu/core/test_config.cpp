// OffGladiusConfig: the paper's defaults, validation messages, and the TOML reader.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "gladius/off_gladius_config.hpp"
#include "host/core/binary_file_format.hpp"
#include "host/core/config_json.hpp"

namespace gladius {
namespace {

using ::testing::HasSubstr;

std::filesystem::path write_toml(const std::string& name, const std::string& text) {
  const auto file = std::filesystem::temp_directory_path() / name;
  std::ofstream(file) << text;
  return file;
}

std::string error_of(const std::filesystem::path& file) {
  try {
    load_config_toml(file);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(Config, PaperDefaultsMatchAppendixB) {
  const auto lunar = OffGladiusConfig::paper_defaults("LunarLander-v3");
  EXPECT_EQ(lunar.iterations, 50000);
  EXPECT_EQ(lunar.xi_steps, 10);
  EXPECT_FLOAT_EQ(lunar.replicas[0].lr_xi, 3e-3f);
  EXPECT_FLOAT_EQ(lunar.replicas[0].lambda, 0.1f);
  const auto acrobot = OffGladiusConfig::paper_defaults("Acrobot-v1");
  EXPECT_FLOAT_EQ(acrobot.replicas[0].lr_xi, 3e-4f);
  const auto cartpole = OffGladiusConfig::paper_defaults("CartPole-v1");
  EXPECT_EQ(cartpole.iterations, 20000);
  EXPECT_FLOAT_EQ(cartpole.replicas[0].lambda, 1.0f);
  EXPECT_EQ(cartpole.batch, 1024);
  EXPECT_FLOAT_EQ(cartpole.gamma, 0.99f);
  EXPECT_EQ(cartpole.hidden, (std::vector<int>{128, 128}));
  EXPECT_THROW(OffGladiusConfig::paper_defaults("Pong-v5"), std::invalid_argument);
}

TEST(Config, ReadsTomlWithReplicaTables) {
  const auto file = write_toml("gladius-good.toml",
                               "gamma = 0.95\nbatch = 256\nhidden = []\nschedule = "
                               "\"inverse_time\"\nschedule_c2 = 10.0\nlambda = 0.5\n"
                               "[[replica]]\nseed = 1\n[[replica]]\nseed = 2\nlr_q = 1e-3\n");
  const OffGladiusConfig c = load_config_toml(file);
  EXPECT_FLOAT_EQ(c.gamma, 0.95f);
  EXPECT_EQ(c.batch, 256);
  EXPECT_TRUE(c.hidden.empty());
  EXPECT_EQ(c.schedule, StepSchedule::kInverseTime);
  ASSERT_EQ(c.replicas.size(), 2u);
  EXPECT_EQ(c.replicas[1].seed, 2u);
  EXPECT_FLOAT_EQ(c.replicas[1].lr_q, 1e-3f);
  EXPECT_FLOAT_EQ(c.replicas[0].lambda, 0.5f);  // top-level keys are every replica's default
}

TEST(Config, RefusesBadTomlNamingFileAndKey) {
  EXPECT_THAT(error_of(write_toml("gladius-unknown.toml", "gama = 0.9\n")),
              HasSubstr("gladius-unknown.toml: unknown key 'gama'"));
  EXPECT_THAT(error_of(write_toml("gladius-type.toml", "batch = \"big\"\n")),
              HasSubstr("'batch' must be"));
  EXPECT_THAT(error_of(write_toml("gladius-range.toml", "gamma = 1.5\n")),
              HasSubstr("gamma = 1.5 is invalid"));
  EXPECT_THAT(error_of(write_toml("gladius-syntax.toml", "gamma = = 1\n")),
              HasSubstr("not valid TOML"));
  EXPECT_THAT(error_of(write_toml("gladius-hidden.toml", "hidden = \"128\"\n")),
              HasSubstr("'hidden' must be an array"));
}

// layer_norm: a TOML boolean, recorded in run.json's config, absent from older records (plain
// networks); in a network's spec JSON it is written only when set.
TEST(Config, LayerNormReadsAndRecords) {
  EXPECT_TRUE(load_config_toml(write_toml("gladius-ln.toml", "layer_norm = true\n")).layer_norm);
  EXPECT_FALSE(OffGladiusConfig{}.layer_norm);
  EXPECT_THAT(error_of(write_toml("gladius-ln-bad.toml", "layer_norm = 1\n")),
              HasSubstr("layer_norm"));
  OffGladiusConfig c;
  c.layer_norm = true;
  nlohmann::json j = config_to_json(c);
  EXPECT_EQ(j.at("layer_norm"), true);
  EXPECT_TRUE(config_from_json(j).layer_norm);
  j.erase("layer_norm");
  EXPECT_FALSE(config_from_json(j).layer_norm);
  j["layer_norm"] = "yes";
  EXPECT_THROW(config_from_json(j), std::invalid_argument);

  const MlpSpec plain{8, {16, 16}, 4}, normed{8, {16, 16}, 4, true};
  EXPECT_FALSE(mlp_spec_to_json(plain).contains("layer_norm"));
  EXPECT_EQ(mlp_spec_from_json(mlp_spec_to_json(plain)), plain);
  EXPECT_EQ(mlp_spec_from_json(mlp_spec_to_json(normed)), normed);
  nlohmann::json spec = mlp_spec_to_json(normed);
  spec["layer_norm"] = 1;
  EXPECT_THROW(mlp_spec_from_json(spec), std::invalid_argument);
}

// ensemble: K consecutive replicas, alike but for distinct seeds, that divide the replicas; a
// TOML key that without [[replica]] tables makes the one run K members with consecutive seeds;
// recorded in run.json's config, absent from older records (every replica alone).
TEST(Config, EnsembleGroupsConsecutiveReplicasAlikeButTheSeed) {
  OffGladiusConfig c;
  c.replicas = std::vector<ReplicaConfig>(6);
  for (std::size_t i = 0; i < 6; ++i) c.replicas[i].seed = 10 + i;
  c.ensemble = 3;
  EXPECT_NO_THROW(c.validate());
  EXPECT_EQ(c.acting_policies(), 2u);
  auto error = [](const OffGladiusConfig& x) {
    try {
      x.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  OffGladiusConfig uneven = c;
  uneven.ensemble = 4;
  EXPECT_THAT(error(uneven), HasSubstr("ensemble = 4 is invalid"));
  EXPECT_THAT(error(uneven), HasSubstr("divides the 6 replicas"));
  uneven.ensemble = 0;
  EXPECT_THAT(error(uneven), HasSubstr("ensemble = 0 is invalid"));
  OffGladiusConfig unlike = c;
  unlike.replicas[4].lr_q = 1e-3f;  // replica 4 is a member of the second ensemble (3, 4, 5)
  EXPECT_THAT(error(unlike), HasSubstr("replicas 3 and 4 act as one policy but differ"));
  unlike.replicas[4].lr_q = c.replicas[4].lr_q;
  unlike.replicas[2].support_filter = 0.5f;
  EXPECT_THAT(error(unlike), HasSubstr("replicas 0 and 2"));
  OffGladiusConfig twins = c;
  twins.replicas[5].seed = twins.replicas[3].seed;
  EXPECT_THAT(error(twins), HasSubstr("replicas 3 and 5 of one ensemble share the seed 13"));
  twins.replicas[5].seed = twins.replicas[0].seed;  // another ensemble's seed is no twin
  EXPECT_NO_THROW(twins.validate());

  const OffGladiusConfig four =
      load_config_toml(write_toml("gladius-ens.toml", "ensemble = 4\nseed = 7\nlr_q = 1e-3\n"));
  EXPECT_EQ(four.ensemble, 4);
  ASSERT_EQ(four.replicas.size(), 4u);
  for (std::size_t m = 0; m < 4; ++m) {
    EXPECT_EQ(four.replicas[m].seed, 7 + m);
    EXPECT_FLOAT_EQ(four.replicas[m].lr_q, 1e-3f);
  }
  const OffGladiusConfig listed = load_config_toml(write_toml(
      "gladius-ens-listed.toml", "ensemble = 2\n[[replica]]\nseed = 1\n[[replica]]\nseed = 5\n"));
  EXPECT_EQ(listed.replicas.size(), 2u);
  EXPECT_EQ(listed.replicas[1].seed, 5u);
  EXPECT_THAT(error_of(write_toml("gladius-ens-odd.toml",
                                  "ensemble = 2\n[[replica]]\nseed = 1\n[[replica]]\nseed = "
                                  "2\n[[replica]]\nseed = 3\n")),
              HasSubstr("divides the 3 replicas"));
  EXPECT_THAT(error_of(write_toml("gladius-ens-zero.toml", "ensemble = 0\n")),
              HasSubstr("ensemble"));

  nlohmann::json j = config_to_json(c);
  EXPECT_EQ(j.at("ensemble"), 3);
  EXPECT_EQ(config_from_json(j).ensemble, 3);
  j.erase("ensemble");
  EXPECT_EQ(config_from_json(j).ensemble, 1);
  j["ensemble"] = "3";
  EXPECT_THROW(config_from_json(j), std::invalid_argument);
}

TEST(Config, ValidateNamesTheField) {
  OffGladiusConfig c;
  c.replicas = {ReplicaConfig{}, ReplicaConfig{0, 3e-4f, -1.0f, 1.0f}};
  try {
    c.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("replica[1].lr_xi = -1"));
  }
}

}  // namespace
}  // namespace gladius
