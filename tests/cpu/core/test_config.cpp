// OffGladiusConfig: the paper's defaults, validation messages, and the TOML reader.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "gladius/off_gladius_config.hpp"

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
