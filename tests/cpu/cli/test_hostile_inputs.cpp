// The `gladius` driver on hostile input: numbers out of their option's range (refused, not
// clamped or wrapped), configs and grids nested deep enough to overflow a recursive parser,
// FIFOs where files are expected, a dataset this user may not read, and a CSV written with a
// byte-order mark. Each refusal is one line on stderr naming the input and a non-zero exit.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "tests/cpu/cli/cli_runner.hpp"

namespace gladius {
namespace {

using test::CliResult;
using test::quoted;
using test::run_cli;
using test::ScratchDir;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

class HostileCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = std::make_unique<ScratchDir>(
        std::string("hostile-") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    data_ = dir() / "data";
    const CliResult r = run("tabular --out " + quoted(data_) + " --episodes 50");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  CliResult run(const std::string& args) { return run_cli(args, dir()); }
  const fs::path& dir() const { return scratch_->path(); }
  std::string train(const std::string& args) {
    return "train --dataset " + quoted(data_) + " --out " + quoted(dir() / "run") + " " + args;
  }

  // A refusal: non-zero exit, exactly one line on stderr, containing every `needle`.
  void expect_refusal(const std::string& args, const std::vector<std::string>& needles) {
    const CliResult r = run(args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(r.err_lines(), 1) << args << "\nstderr: " << r.err;
    for (const auto& n : needles) EXPECT_THAT(r.err, HasSubstr(n)) << args;
  }

  fs::path write(const std::string& name, const std::string& text) {
    const fs::path file = dir() / name;
    std::ofstream(file, std::ios::binary) << text;
    return file;
  }

  std::unique_ptr<ScratchDir> scratch_;
  fs::path data_;
};

TEST_F(HostileCliTest, NumbersOutOfRangeAreRefusedNotClampedOrWrapped) {
  // CLI11 alone clamped the first to INT64_MAX and wrapped the second to 2^64 - 1.
  expect_refusal(train("--iters 99999999999999999999"),
                 {"--iters", "'99999999999999999999' is out of range",
                  "[-9223372036854775808, 9223372036854775807]"});
  expect_refusal(train("--seed -1"),
                 {"--seed", "'-1' is negative: expected a non-negative integer"});
  expect_refusal(train("--eval-seed -5 --env CartPole-v1"), {"--eval-seed", "'-5' is negative"});
  expect_refusal(train("--batch 4294967303"),
                 {"--batch", "'4294967303' is out of range", "[-2147483648, 2147483647]"});
  expect_refusal(train("--gamma 1e39"), {"--gamma", "'1e39' is out of range for a float"});
  expect_refusal(train("--gamma nan"), {"--gamma", "'nan' is not a finite number"});
  expect_refusal(train("--lr-q 1e39"), {"--lr-q '1e39' is invalid"});
  expect_refusal("tabular --out " + quoted(dir() / "t") + " --states 0x10",
                 {"--states", "'0x10' is not a decimal integer"});
  expect_refusal(train("--seed 18446744073709551615 --seeds 2"),
                 {"--seed 18446744073709551615 with --seeds 2 runs past the largest seed"});
  expect_refusal(train("--hidden 128,99999999999"), {"--hidden '128,99999999999' is invalid"});
  // In range still reads as written.
  const CliResult ok =
      run(train("--iters 20 --log-every 10 --hidden none --batch 32 --seed 18446744073709551615"));
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

TEST_F(HostileCliTest, DeeplyNestedConfigsAndGridsAreOneLineErrors) {
  // 50 000 levels overflowed cpptoml's recursion: a segmentation fault in train and sweep.
  const std::string deep = std::string(50000, '[') + std::string(50000, ']');
  const fs::path config = write("deep.toml", "hidden = " + deep + "\n");
  expect_refusal(train("--config " + quoted(config)),
                 {"deep.toml: nests tables and arrays 50000 levels deep"});
  const fs::path grid = write("grid.toml", "algo = " + deep + "\n");
  expect_refusal("sweep --grid " + quoted(grid) + " --out " + quoted(dir() / "sweep"),
                 {"grid.toml: nests tables and arrays 50000 levels deep"});
  expect_refusal(train("--config " + quoted(write("batch.toml", "batch = 4294967303\n"))),
                 {"batch.toml: key 'batch' = 4294967303 is out of range"});
}

TEST_F(HostileCliTest, FifosAreRefusedByNameInsteadOfBlocking) {
  const fs::path fifo = dir() / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Each would block forever in open() without the checks (no writer ever comes).
  expect_refusal(train("--config " + quoted(fifo)), {"pipe: is a FIFO (named pipe)"});
  expect_refusal("train --dataset " + quoted(fifo) + " --out " + quoted(dir() / "run"),
                 {"pipe: is a FIFO (named pipe), not a regular file"});
  expect_refusal("sweep --grid " + quoted(fifo) + " --out " + quoted(dir() / "sweep"),
                 {"pipe: is a FIFO"});
}

TEST_F(HostileCliTest, AnUnreadableDatasetIsPermissionDeniedNotNotHdf5) {
  const fs::path file = data_ / "data" / "main_data.hdf5";
  fs::permissions(file, fs::perms::none);
  // Root reads any file whatever its mode: as root, run the driver as `nobody` (setpriv is
  // util-linux's), who must still reach the file through the scratch folders.
  std::string launcher;
  if (::geteuid() == 0) {
    launcher = "setpriv --reuid=65534 --regid=65534 --clear-groups";
    for (fs::path p = data_ / "data"; p != dir().parent_path(); p = p.parent_path()) {
      fs::permissions(p, fs::perms::owner_all | fs::perms::others_exec | fs::perms::group_exec);
    }
  }
  const CliResult r = run_cli(train(""), dir(), launcher);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("main_data.hdf5: permission denied: the Minari dataset file "
                               "cannot be read by this user"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("not an HDF5 file")));
}

TEST_F(HostileCliTest, ACsvWithAByteOrderMarkKeepsItsFirstRow) {
  const CliResult trained = run(train("--iters 20 --log-every 10 --hidden none --batch 32"));
  ASSERT_EQ(trained.exit_code, 0) << trained.err;
  // states.csv has no header: with the mark unstripped, row 0 was taken for one and dropped.
  const std::string states = test::read_text(data_ / "states.csv");
  const fs::path bom = write("bom.csv", "\xEF\xBB\xBF" + states);
  const CliResult plain =
      run("q --checkpoint " + quoted(dir() / "run") + " --obs " + quoted(data_ / "states.csv"));
  const CliResult marked = run("q --checkpoint " + quoted(dir() / "run") + " --obs " + quoted(bom));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  ASSERT_EQ(marked.exit_code, 0) << marked.err;
  EXPECT_EQ(marked.out, plain.out);
  EXPECT_EQ(std::count(plain.out.begin(), plain.out.end(), '\n'), 1 + 6);  // header + 6 states
  const fs::path fifo = dir() / "obs-pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expect_refusal("q --checkpoint " + quoted(dir() / "run") + " --obs " + quoted(fifo),
                 {"obs-pipe: is a FIFO"});
  expect_refusal("q --checkpoint " + quoted(dir() / "run") + " --obs " +
                     quoted(write("huge.csv", "1,2,3,4,5,1e39\n")),
                 {"huge.csv:1 column 6: '1e39' is not a finite number a float can hold"});
}

}  // namespace
}  // namespace gladius
