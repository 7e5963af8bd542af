// The TOML readers (training config, sweep grid) on input meant to slip past them: integers
// that a narrowing would cut to a valid value, wrongly typed and misspelled keys (in
// [[replica]] tables too), nesting deep enough to overflow cpptoml's recursion, files that are
// not regular, and a byte-order mark. Each is refused naming the file and the key, or read
// exactly as written.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "gladius/off_gladius_config.hpp"
#include "host/core/sweep_grid.hpp"
#include "host/core/toml_file.hpp"

namespace gladius {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

fs::path scratch_root() {
  return fs::temp_directory_path() / ("gladius-toml-" + std::to_string(::getpid()));
}
// Removes the scratch folder when the test program ends.
class RemoveScratch : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(scratch_root(), ec);
  }
};
const auto* const kRemoveScratch = ::testing::AddGlobalTestEnvironment(new RemoveScratch);

fs::path write_toml(const std::string& name, const std::string& text) {
  const fs::path dir = scratch_root();
  fs::create_directories(dir);
  const fs::path file = dir / name;
  std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
  return file;
}

std::string config_error(const std::string& name, const std::string& text) {
  try {
    load_config_toml(write_toml(name, text));
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(loaded)";
}

std::string grid_error(const std::string& name, const std::string& text) {
  try {
    load_sweep_grid(write_toml(name, text));
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(loaded)";
}

std::string nested(int depth, const std::string& inner = "1") {
  return std::string(static_cast<std::size_t>(depth), '[') + inner +
         std::string(static_cast<std::size_t>(depth), ']');
}

TEST(ConfigHostile, IntegersBeyondTheirFieldAreRefusedNotCut) {
  // 4294967303 = 2^32 + 7 and 4294967298 = 2^32 + 2 used to become batch 7 and xi_steps 2.
  EXPECT_THAT(config_error("batch.toml", "batch = 4294967303\n"),
              AllOf(HasSubstr("batch.toml: key 'batch' = 4294967303 is out of range"),
                    HasSubstr("[1, 16777216]")));
  EXPECT_THAT(config_error("xi.toml", "xi_steps = 4294967298\n"),
              HasSubstr("key 'xi_steps' = 4294967298 is out of range"));
  EXPECT_THAT(config_error("hidden.toml", "hidden = [128, 4294967424]\n"),
              HasSubstr("key 'hidden' holds 4294967424, outside [1, 4096]"));
  EXPECT_THAT(config_error("seed.toml", "seed = -1\n"),
              HasSubstr("key 'seed' = -1 is out of range: expected an integer in [0,"));
  EXPECT_THAT(config_error("huge.toml", "iterations = 99999999999999999999\n"),
              AllOf(HasSubstr("huge.toml: not valid TOML"), HasSubstr("out of range")));
  EXPECT_THAT(config_error("float.toml", "lr_q = 1e39\n"),
              HasSubstr("key 'lr_q' holds 1e+39, not a finite number a float can hold"));
  // (xi_steps + 1) x batch rows must fit the backends' int row counts.
  EXPECT_THAT(config_error("rows.toml", "batch = 16777216\nxi_steps = 100\n"),
              HasSubstr("(xi_steps + 1) x batch = 1694498816 is invalid"));
}

TEST(ConfigHostile, WrongTypesAndUnknownKeysAreErrorsEverywhere) {
  EXPECT_THAT(config_error("lr.toml", "lr_q = \"fast\"\n"),
              HasSubstr("key 'lr_q' must be a number, found a string"));
  EXPECT_THAT(config_error("sched.toml", "schedule = 1\n"),
              HasSubstr("key 'schedule' must be a string, found an integer"));
  EXPECT_THAT(config_error("rep-typo.toml", "[[replica]]\nseed = 1\nlr_qq = 1e-3\n"),
              AllOf(HasSubstr("rep-typo.toml [[replica]] 0: key 'lr_qq' is unknown in a "
                              "[[replica]] table"),
                    HasSubstr("known: seed, lr_q, lr_xi, lambda")));
  EXPECT_THAT(config_error("rep-type.toml", "[[replica]]\nseed = 1\n[[replica]]\nlambda = \"x\"\n"),
              HasSubstr("[[replica]] 1: key 'lambda' must be a number, found a string"));
  EXPECT_THAT(config_error("rep-table.toml", "[replica]\nseed = 1\n"),
              HasSubstr("key 'replica' must be [[replica]] tables, found a table"));
  EXPECT_THAT(config_error("rep-value.toml", "replica = 5\n"),
              HasSubstr("key 'replica' must be [[replica]] tables, found an integer"));
  EXPECT_THAT(config_error("sub.toml", "[adam]\nbeta1 = 0.9\n"), HasSubstr("unknown key 'adam'"));
  // The per-replica keys read in [[replica]] tables are the ones read at the top level.
  const OffGladiusConfig c = load_config_toml(
      write_toml("good.toml", "lr_q = 1\n[[replica]]\nseed = 3\n[[replica]]\nlambda = 2\n"));
  ASSERT_EQ(c.replicas.size(), 2u);
  EXPECT_EQ(c.replicas[0].seed, 3u);
  EXPECT_FLOAT_EQ(c.replicas[0].lr_q, 1.0f);  // an integer is accepted as a number
  EXPECT_FLOAT_EQ(c.replicas[1].lambda, 2.0f);
}

TEST(ConfigHostile, DeepNestingIsRefusedBeforeTheParserRecurses) {
  // 50 000 levels crashed `gladius train` and `gladius sweep` with a stack overflow.
  EXPECT_THAT(config_error("deep.toml", "hidden = " + nested(50000) + "\n"),
              AllOf(HasSubstr("deep.toml: nests tables and arrays 50000 levels deep"),
                    HasSubstr("the limit is 32")));
  std::string inline_tables = "x = ";
  for (int i = 0; i < 50000; ++i) inline_tables += "{a = ";
  EXPECT_THAT(config_error("inline.toml", inline_tables + "1\n"), HasSubstr("levels deep"));
  std::string dotted = "a";
  for (int i = 0; i < 50000; ++i) dotted += ".a";
  EXPECT_THAT(config_error("dotted.toml", dotted + " = 1\n"), HasSubstr("levels deep"));
  EXPECT_THAT(config_error("header.toml", "[" + dotted + "]\n"), HasSubstr("levels deep"));
  EXPECT_THAT(grid_error("grid-deep.toml", "algo = " + nested(50000, "\"cql\"") + "\n"),
              HasSubstr("grid-deep.toml: nests tables and arrays 50000 levels deep"));
}

TEST(ConfigHostile, NestingIsMeasuredOutsideStringsAndComments) {
  EXPECT_EQ(toml_nesting_depth("a = 1\n"), 0);
  EXPECT_EQ(toml_nesting_depth("hidden = [128, 128]\n"), 1);
  EXPECT_EQ(toml_nesting_depth("m = [[1, 2], [3]]\n"), 2);
  EXPECT_EQ(toml_nesting_depth("[[replica]]\nseed = 1\n"), 2);  // an array, a table in it
  EXPECT_EQ(toml_nesting_depth("[a.b]\nc.d = {e = [1]}\n"), 4);
  // Brackets and dots inside strings and comments are text.
  EXPECT_EQ(toml_nesting_depth("s = \"[[[[{{{{.\"\n# [[[[[[[\nt = '[[[['\n"), 0);
  EXPECT_EQ(toml_nesting_depth("s = \"\"\"\n[[[[\n\"\"\"\n"), 0);
  EXPECT_EQ(toml_nesting_depth("\"a.b.c\" = 1\n"), 0);
  EXPECT_EQ(toml_nesting_depth("lr = [3.0e-4, 1.0e-3]\n"), 1);
  EXPECT_EQ(toml_nesting_depth("x = " + nested(40)), 40);
  // Brackets opening a line are a table header, which cpptoml reads without recursing.
  EXPECT_EQ(toml_nesting_depth(nested(40)), 2);
}

TEST(ConfigHostile, NonRegularFilesAreRefusedAndABomIsSkipped) {
  const fs::path fifo = write_toml("placeholder.toml", "").parent_path() / "fifo.toml";
  fs::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    load_config_toml(fifo);  // would block in open() without the check
    ADD_FAILURE() << "a FIFO loaded";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("fifo.toml"), HasSubstr("is a FIFO"),
                                HasSubstr("pass the config file itself")));
  }
  try {
    load_sweep_grid(fifo);
    ADD_FAILURE() << "a FIFO loaded";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("is a FIFO"));
  }
  EXPECT_THAT(config_error("big.toml", std::string(kMaxTomlBytes + 1, '#')),
              HasSubstr("more than the 1048576 bytes a config file may have"));
  const OffGladiusConfig c =
      load_config_toml(write_toml("bom.toml", "\xEF\xBB\xBFgamma = 0.5\nbatch = 64\n"));
  EXPECT_FLOAT_EQ(c.gamma, 0.5f);
  EXPECT_EQ(c.batch, 64);
}

TEST(SweepGridHostile, RefusesWhatWouldExpandOrNarrowSilently) {
  const std::string dataset = "[[dataset]]\nenv = \"none\"\npath = \"d\"\n";
  EXPECT_THAT(grid_error("seeds.toml", "algo = \"cql\"\nseeds = 1000000000000\n" + dataset),
              HasSubstr("key 'seeds' = 1000000000000 is more seeds than a sweep may run"));
  EXPECT_THAT(grid_error("batch.toml", "algo = \"cql\"\nbatch = 4294967303\n" + dataset),
              HasSubstr("key 'batch' = 4294967303 is out of range"));
  EXPECT_THAT(grid_error("name.toml",
                         "algo = \"cql\"\n[[dataset]]\nenv = \"none\"\npath = \"d\"\nname = 5\n"),
              HasSubstr("key 'name' must be a string, found an integer"));
  EXPECT_THAT(grid_error("env.toml", "algo = \"cql\"\n[[dataset]]\nenv = 1\npath = \"d\"\n"),
              HasSubstr("key 'env' must be a string"));
  std::string many = "algo = [\"off-gladius\", \"cql\", \"optidice\"]\nseeds = 1000000\n";
  many += "lr_q = [1.0, 2.0]\n" + dataset;
  EXPECT_THAT(grid_error("runs.toml", many),
              AllOf(HasSubstr("the grid expands to 6000000 runs"), HasSubstr("at most 1048576")));
  EXPECT_THAT(grid_error("ok.toml", "algo = \"cql\"\nseeds = 3\n" + dataset), "(loaded)");
}

}  // namespace
}  // namespace gladius
