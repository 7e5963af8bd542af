// Write errors (DESIGN.md section 13): a full disk or a file-size limit stops `gladius train` with
// the error, keeping its last checkpoint, from which it resumes bit for bit; `tabular` and
// `collect` fail with one line naming the file, leave no partial file, and never crash; a table
// written to a full standard output is an error, not a success.
#include <sys/wait.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "gladius/checkpoint.hpp"
#include "tests/cpu/cli/cli_runner.hpp"

namespace gladius {
namespace {

using test::CliResult;
using test::quoted;
using test::read_text;
using test::run_cli;
using test::ScratchDir;
using ::testing::HasSubstr;

namespace fs = std::filesystem;

// Runs `gladius args` under `shell_prefix` (shell commands run first, in the same shell), stdout
// to `stdout_file`; the exit status decoded as run_cli does, -1 when killed by a signal.
CliResult run_shell(const std::string& shell_prefix, const std::string& args,
                    const fs::path& scratch, const std::string& stdout_file = "/dev/null") {
  const fs::path err = scratch / "shell.stderr";
  const std::string command = shell_prefix + " '" + GLADIUS_CLI_PATH + "' " + args + " >" +
                              stdout_file + " 2>'" + err.string() + "'";
  const int status = std::system(command.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = read_text(err);
  return r;
}

// Files may grow to 64 blocks (32 or 64 KiB, as the shell counts them); SIGXFSZ ignored, so a
// write past the limit fails with EFBIG as a write to a full disk fails with ENOSPC.
const std::string kFileSizeLimit = "ulimit -f 64; trap '' XFSZ;";

// A tmpfs of `size` mounted over `dir` in a private mount namespace, when the machine allows
// one (unprivileged user namespaces); then `run` runs inside it. Empty when it does not.
std::string in_full_tmpfs(const fs::path& dir, const std::string& size) {
  const std::string probe = "unshare -rm sh -c 'mount -t tmpfs -o size=" + size + " tmpfs " +
                            quoted(dir) + "' >/dev/null 2>&1";
  if (std::system(probe.c_str()) != 0) return "";
  return "unshare -rm sh -c \"mount -t tmpfs -o size=" + size + " tmpfs '" + dir.string() +
         "' && exec \\\"\\$0\\\" \\\"\\$@\\\"\"";
}

class WriteErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    scratch_ = std::make_unique<ScratchDir>(
        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    data_ = dir() / "data";
    const CliResult r = run_cli("tabular --out " + quoted(data_) + " --episodes 300", dir());
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const fs::path& dir() const { return scratch_->path(); }
  std::string train(const fs::path& out, int iterations = 2000) const {
    return "train --dataset " + quoted(data_) + " --out " + quoted(out) +
           " --hidden 4 --batch 16 --xi-steps 2 --log-every 1 --checkpoint-every 50 --iters " +
           std::to_string(iterations);
  }
  void expect_no_partial_files(const fs::path& folder) {
    if (!fs::exists(folder)) return;
    for (const auto& entry : fs::recursive_directory_iterator(folder)) {
      const std::string name = entry.path().filename().string();
      EXPECT_EQ(name.find(".partial"), std::string::npos) << entry.path();
      EXPECT_EQ(name.find(".tmp."), std::string::npos) << entry.path();
    }
  }

  std::unique_ptr<ScratchDir> scratch_;
  fs::path data_;
};

TEST_F(WriteErrors, AFailedMetricsWriteStopsTrainingKeepingTheLastCheckpoint) {
  const fs::path out = dir() / "run";
  const CliResult r = run_shell(kFileSizeLimit, train(out), dir());
  ASSERT_EQ(r.exit_code, 1) << r.err;  // an error, not a crash
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr((out / "metrics.csv").string() + ": write failed (File too large)"));
  EXPECT_THAT(r.err, HasSubstr("the last checkpoint is"));
  EXPECT_THAT(r.err, HasSubstr("--resume " + out.string()));
  // Training stopped there: no checkpoint past the failure, the last one whole.
  const Checkpoint last = load_checkpoint(resolve_checkpoint(out));
  EXPECT_GT(last.iteration(), 0);
  EXPECT_LT(last.iteration(), 2000);
  EXPECT_FALSE(fs::exists(out / "checkpoint-2000.gckpt"));

  // With room again, the run continues to the same bits as one that never failed.
  const CliResult resumed = run_cli("train --resume " + quoted(out), dir());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const fs::path whole = dir() / "whole";
  ASSERT_EQ(run_cli(train(whole), dir()).exit_code, 0);
  EXPECT_EQ(read_text(out / "checkpoint-2000.gckpt"), read_text(whole / "checkpoint-2000.gckpt"));
}

TEST_F(WriteErrors, TabularAndCollectFailCleanlyPastAFileSizeLimit) {
  const fs::path tab = dir() / "tab";
  const CliResult t = run_shell(kFileSizeLimit, "tabular --out " + quoted(tab), dir());
  EXPECT_EQ(t.exit_code, 1) << t.err;
  EXPECT_EQ(t.err_lines(), 1) << t.err;
  EXPECT_THAT(t.err, HasSubstr("main_data.hdf5"));
  EXPECT_THAT(t.err, HasSubstr("File too large"));
  EXPECT_FALSE(fs::exists(tab / "data" / "main_data.hdf5"));
  expect_no_partial_files(tab);

  const fs::path col = dir() / "col";
  const CliResult c = run_shell(kFileSizeLimit,
                                "collect --env CartPole-v1 --behavior heuristic --transitions "
                                "20000 --random-transitions 5000 --out " +
                                    quoted(col),
                                dir());
  EXPECT_EQ(c.exit_code, 1) << c.err;
  EXPECT_EQ(c.err_lines(), 1) << c.err;
  EXPECT_THAT(c.err, HasSubstr("main_data.hdf5"));
  EXPECT_FALSE(fs::exists(col / "data" / "main_data.hdf5"));
  EXPECT_FALSE(fs::exists(col / "collection.json"));
  expect_no_partial_files(col);
}

TEST_F(WriteErrors, AFullDiskIsReportedAsSuch) {
  const fs::path disk = dir() / "disk";
  fs::create_directories(disk);
  const std::string full = in_full_tmpfs(disk, "48k");
  if (full.empty()) GTEST_SKIP() << "this machine cannot mount a private tmpfs (unshare -rm)";
  const CliResult t = run_shell(full, "tabular --out " + quoted(disk / "tab"), dir());
  EXPECT_EQ(t.exit_code, 1) << t.err;
  EXPECT_EQ(t.err_lines(), 1) << t.err;
  EXPECT_THAT(t.err, HasSubstr("No space left on device"));

  const CliResult c = run_shell(full,
                                "collect --env CartPole-v1 --behavior heuristic --transitions "
                                "20000 --random-transitions 5000 --out " +
                                    quoted(disk / "col"),
                                dir());
  EXPECT_EQ(c.exit_code, 1) << c.err;
  EXPECT_EQ(c.err_lines(), 1) << c.err;
  EXPECT_THAT(c.err, HasSubstr("No space left on device"));

  const CliResult r = run_shell(full, train(disk / "run"), dir());
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  // The metrics or a checkpoint, whichever write found the disk full first. (What is left on
  // the disk goes with the private mount; the file-size test above checks the checkpoint.)
  EXPECT_THAT(r.err, HasSubstr("No space left on device"));
}

TEST_F(WriteErrors, AFullStandardOutputIsAnError) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this machine";
  const fs::path out = dir() / "run";
  ASSERT_EQ(run_cli(train(out, 10), dir()).exit_code, 0);
  const CliResult q =
      run_shell("", "q --checkpoint " + quoted(out) + " --obs " + quoted(data_ / "states.csv"),
                dir(), "/dev/full");
  EXPECT_EQ(q.exit_code, 1) << q.err;
  EXPECT_EQ(q.err_lines(), 1) << q.err;
  EXPECT_THAT(q.err, HasSubstr("writing to standard output failed"));
}

}  // namespace
}  // namespace gladius
