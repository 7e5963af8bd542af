// The life of a run folder (DESIGN.md section 13), end to end through the `gladius` binary: the
// lock, --force, stale temporaries, the checkpoint schedule, stop signals really sent to a
// running `gladius train`, --resume equal bit for bit to an uninterrupted run, divergence, and
// `gladius tabular` refusing to overwrite.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gladius/checkpoint.hpp"
#include "gladius/loss_metrics.hpp"
#include "tests/cpu/cli/cli_runner.hpp"

extern char** environ;

namespace gladius {
namespace {

using test::CliResult;
using test::quoted;
using test::read_text;
using test::run_cli;
using test::ScratchDir;
using ::testing::HasSubstr;
using ::testing::Not;

namespace fs = std::filesystem;

// A `gladius` process started without a shell, so that a signal reaches gladius itself.
class Gladius {
 public:
  Gladius(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
    std::vector<std::string> argv_strings{GLADIUS_CLI_PATH};
    argv_strings.insert(argv_strings.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& s : argv_strings) argv.push_back(s.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int rc = posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) pid_ = -1;
  }
  ~Gladius() {
    signal(SIGKILL);
    wait();
  }
  Gladius(const Gladius&) = delete;
  Gladius& operator=(const Gladius&) = delete;
  pid_t pid() const { return pid_; }
  // The raw wait status, once the process has ended.
  int wait() {
    while (pid_ > 0) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, 0);
      if (r == pid_) {
        reaped(status);
      } else if (r < 0 && errno != EINTR) {
        pid_ = -1;
      }
    }
    return status_;
  }
  // Sends `signal` while the process runs (never to a pid that may have been reused).
  void signal(int signal) {
    if (running()) ::kill(pid_, signal);
  }
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) != pid_) return true;
    reaped(status);
    return false;
  }

 private:
  void reaped(int status) {
    status_ = status;
    pid_ = -1;  // never signalled again: the pid may already be another process's
  }
  pid_t pid_ = -1;
  int status_ = 0;
};

// run.json without what names the invocation rather than the run (the command line, naming
// each run's own folder, and the start time), which differ between any two runs; every other
// byte must match.
std::string run_record_without_invocation(const fs::path& file) {
  nlohmann::json record = nlohmann::json::parse(read_text(file));
  EXPECT_TRUE(record.contains("command_line") && record.contains("started_at")) << file;
  record.erase("command_line");
  record.erase("started_at");
  return record.dump(2);
}

// Rows of a metrics CSV without the wall-time columns (it_per_s, elapsed_s), which differ between
// any two runs; everything else must match bit for bit (the values are printed exactly as the
// floats were).
std::vector<std::string> metrics_without_timing(const fs::path& file) {
  std::istringstream in(read_text(file));
  std::string line;
  std::vector<std::string> rows;
  std::vector<bool> drop;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream cs(line);
    std::string cell;
    while (std::getline(cs, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    if (drop.empty()) {
      for (const std::string& name : cells)
        drop.push_back(name == "it_per_s" || name == "elapsed_s");
    }
    std::string kept;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (i < drop.size() && drop[i]) continue;
      kept += cells[i] + ",";
    }
    rows.push_back(kept);
  }
  return rows;
}

// The last iteration in a metrics CSV (0 before the first row).
std::int64_t last_logged_iteration(const fs::path& file) {
  std::istringstream in(read_text(file));
  std::string line, last;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
  }
  return last.empty() ? 0 : std::stoll(last.substr(0, last.find(',')));
}

std::vector<std::string> checkpoint_names(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("checkpoint-", 0) == 0) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

class RunLifecycle : public ::testing::Test {
 protected:
  void SetUp() override {
    // One thread per run: timings that hold on a loaded machine, where OpenMP threads that
    // spin-wait on shared cores slow a run by orders of magnitude. (The numbers do not depend
    // on the thread count, DESIGN.md section 2.4.)
    ::setenv("OMP_NUM_THREADS", "1", 1);
    scratch_ = std::make_unique<ScratchDir>(
        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    data_ = dir() / "data";
    const CliResult r = run("tabular --out " + quoted(data_) + " --episodes 300");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  CliResult run(const std::string& args) { return run_cli(args, dir()); }
  const fs::path& dir() const { return scratch_->path(); }
  std::string small_train(const fs::path& out) const {
    return "train --dataset " + quoted(data_) + " --out " + quoted(out) +
           " --hidden 4 --batch 16 --xi-steps 2 ";
  }
  // A run long enough (a second or two) for a signal to land in its middle, on the tabular data
  // or on `dataset`.
  std::vector<std::string> long_train(const fs::path& out) const { return long_train(out, data_); }
  std::vector<std::string> long_train(const fs::path& out, const fs::path& dataset) const {
    return {"train",
            "--dataset",
            dataset.string(),
            "--out",
            out.string(),
            "--hidden",
            "32,32",
            "--batch",
            "128",
            "--xi-steps",
            "2",
            "--iters",
            "3000",
            "--log-every",
            "20",
            "--checkpoint-every",
            "500",
            "--seeds",
            "2",
            "--lr-q",
            "1e-3"};
  }
  // Starts `args`, waits until its metrics reach `iteration`, then sends `signal`; returns the
  // wait status.
  int interrupt(const std::vector<std::string>& args, const fs::path& out, std::int64_t iteration,
                int signal) {
    Gladius child(args, dir() / "child.stdout", dir() / "child.stderr");
    EXPECT_GT(child.pid(), 0);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
    while (child.running() && std::chrono::steady_clock::now() < deadline) {
      if (fs::exists(out / "metrics.csv") &&
          last_logged_iteration(out / "metrics.csv") >= iteration)
        break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    EXPECT_TRUE(child.running()) << "the run ended before it could be interrupted: "
                                 << read_text(dir() / "child.stderr");
    child.signal(signal);
    return child.wait();
  }

  std::unique_ptr<ScratchDir> scratch_;
  fs::path data_;
};

TEST_F(RunLifecycle, ASecondRunOnAHeldFolderIsRefused) {
  const fs::path out = dir() / "run";
  fs::create_directories(out);
  // This process holds the folder as a running gladius would.
  const int fd = ::open((out / "gladius.lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  char host[256] = {};
  ::gethostname(host, sizeof(host) - 1);
  const std::string line = "pid " + std::to_string(::getpid()) + " host " + host + "\n";
  ASSERT_EQ(::write(fd, line.data(), line.size()), static_cast<ssize_t>(line.size()));
  const CliResult r = run(small_train(out) + "--iters 5");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("in use by another gladius run"));
  EXPECT_THAT(r.err, HasSubstr("process " + std::to_string(::getpid())));
  EXPECT_TRUE(checkpoint_names(out).empty());
  EXPECT_FALSE(fs::exists(out / "metrics.csv"));
  ::close(fd);
  // Released: the folder is free again.
  const CliResult again = run(small_train(out) + "--iters 5");
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.out, HasSubstr("taking over"));  // the file this test left behind
  EXPECT_FALSE(fs::exists(out / "gladius.lock"));    // removed by the run as it ended
}

// Holds `file` as a running gladius would; released when the returned descriptor is closed.
int hold_lock(const fs::path& file) {
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT, 0644);
  if (fd >= 0 && ::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

TEST_F(RunLifecycle, SweepsAndCollectionsRefuseAHeldFolder) {
  const fs::path sweep = dir() / "sweep";
  fs::create_directories(sweep);
  std::ofstream(dir() / "grid.toml")
      << "algo = \"off-gladius\"\niterations = 10\nlog_every = 10\nbatch = 16\nhidden = [4]\n"
         "[[dataset]]\nenv = \"none\"\nname = \"tab\"\npath = \"data\"\n";
  int fd = hold_lock(sweep / "results.csv.lock");
  ASSERT_GE(fd, 0);
  const std::string sweep_args =
      "sweep --grid " + quoted(dir() / "grid.toml") + " --out " + quoted(sweep);
  CliResult r = run(sweep_args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("in use by another gladius run"));
  EXPECT_FALSE(fs::exists(sweep / "results.csv"));
  // A shard locks its own table: it may run beside the held one.
  r = run(sweep_args + " --shard 0/2");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(sweep / "results-shard-0-of-2.csv"));
  ::close(fd);
  r = run(sweep_args);
  EXPECT_EQ(r.exit_code, 0) << r.err;

  const fs::path col = dir() / "col";
  fs::create_directories(col);
  fd = hold_lock(col / "gladius.lock");
  ASSERT_GE(fd, 0);
  const std::string collect =
      "collect --env CartPole-v1 --behavior random --transitions 100 "
      "--random-transitions 0 --out " +
      quoted(col);
  r = run(collect);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("in use by another gladius run"));
  EXPECT_FALSE(fs::exists(col / "data" / "main_data.hdf5"));
  ::close(fd);
  r = run(collect);
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST_F(RunLifecycle, AStaleLockIsTakenOverAndTemporariesAreCleared) {
  const fs::path out = dir() / "run";
  fs::create_directories(out);
  std::ofstream(out / "gladius.lock") << "pid 999999999 host elsewhere\n";
  std::ofstream(out / "checkpoint-7.gckpt.tmp.4242") << std::string(1000, 'x');
  std::ofstream(out / "run.json.tmp.17") << "{";
  std::ofstream(out / "notes.txt") << "mine\n";
  const CliResult r = run(small_train(out) + "--iters 5");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("taking over"));
  EXPECT_THAT(r.out, HasSubstr("process 999999999"));
  EXPECT_THAT(r.out, HasSubstr("checkpoint-7.gckpt.tmp.4242 (1000 bytes)"));
  EXPECT_FALSE(fs::exists(out / "checkpoint-7.gckpt.tmp.4242"));
  EXPECT_FALSE(fs::exists(out / "run.json.tmp.17"));
  EXPECT_TRUE(fs::exists(out / "notes.txt"));  // not a file of gladius: left alone
  EXPECT_FALSE(fs::exists(out / "gladius.lock"));
}

TEST_F(RunLifecycle, ForceRemovesTheEarlierRunsFiles) {
  const fs::path out = dir() / "run";
  ASSERT_EQ(run(small_train(out) + "--iters 30 --log-every 10 --checkpoint-every 10 "
                                   "--keep-checkpoints 0")
                .exit_code,
            0);
  EXPECT_EQ(checkpoint_names(out),
            (std::vector<std::string>{"checkpoint-10.gckpt", "checkpoint-20.gckpt",
                                      "checkpoint-30.gckpt"}));
  std::ofstream(out / "notes.txt") << "mine\n";
  // Without --force: refused, nothing touched.
  const CliResult refused = run(small_train(out) + "--iters 5");
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_THAT(refused.err, HasSubstr("--force"));
  EXPECT_THAT(refused.err, HasSubstr("--resume"));
  EXPECT_EQ(checkpoint_names(out).size(), 3u);

  const CliResult forced = run(small_train(out) + "--iters 5 --log-every 5 --force");
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_THAT(forced.out, HasSubstr("removed the 5 files of the earlier run"));
  // Only the new run's checkpoint, so `q` reads this run and not the older one at 30.
  EXPECT_EQ(checkpoint_names(out), std::vector<std::string>{"checkpoint-5.gckpt"});
  EXPECT_EQ(last_logged_iteration(out / "metrics.csv"), 5);
  EXPECT_EQ(load_checkpoint(resolve_checkpoint(out)).iteration(), 5);
  EXPECT_TRUE(fs::exists(out / "notes.txt"));
}

TEST_F(RunLifecycle, CheckpointsFollowTheScheduleAndTheLatestAreKept) {
  // Every 25 iterations, at each multiple itself, between two log points too; keep 2.
  const fs::path a = dir() / "a";
  ASSERT_EQ(run(small_train(a) + "--iters 100 --log-every 10 --checkpoint-every 25 "
                                 "--keep-checkpoints 2")
                .exit_code,
            0);
  EXPECT_EQ(checkpoint_names(a),
            (std::vector<std::string>{"checkpoint-100.gckpt", "checkpoint-75.gckpt"}));
  EXPECT_EQ(last_logged_iteration(a / "metrics.csv"), 100);
  // Checkpoint 75 holds the metric sums of iterations 71 to 75, not read yet.
  const std::vector<float> sums = load_checkpoint(a / "checkpoint-75.gckpt").state.metric_sums;
  ASSERT_FALSE(sums.empty());
  EXPECT_NE(sums[kDescentSteps], 0.0f);
  // The default: a tenth of the run, the last 3 kept.
  const fs::path b = dir() / "b";
  ASSERT_EQ(run(small_train(b) + "--iters 100 --log-every 10").exit_code, 0);
  EXPECT_EQ(checkpoint_names(b),
            (std::vector<std::string>{"checkpoint-100.gckpt", "checkpoint-80.gckpt",
                                      "checkpoint-90.gckpt"}));
  // The wall-time bound: with a tiny one, every chunk end writes a checkpoint.
  const fs::path c = dir() / "c";
  ASSERT_EQ(run(small_train(c) + "--iters 40 --log-every 10 --checkpoint-every 1000 "
                                 "--checkpoint-minutes 1e-9 --keep-checkpoints 0")
                .exit_code,
            0);
  EXPECT_EQ(checkpoint_names(c).size(), 4u);
  for (const std::string& name : checkpoint_names(c)) {
    EXPECT_EQ(name.find(".tmp"), std::string::npos);
    EXPECT_NO_THROW(load_checkpoint(c / name)) << name;
  }
  // Bad values are refused before the folder is touched.
  for (const std::string bad :
       {"--checkpoint-every 0", "--keep-checkpoints -1", "--checkpoint-minutes 0"}) {
    const CliResult r = run(small_train(dir() / "bad") + "--iters 5 " + bad);
    EXPECT_NE(r.exit_code, 0) << bad;
    EXPECT_EQ(r.err_lines(), 1) << r.err;
    EXPECT_THAT(r.err, HasSubstr(bad.substr(0, bad.find(' ')))) << bad;
    EXPECT_FALSE(fs::exists(dir() / "bad" / "run.json"));
  }
}

TEST_F(RunLifecycle, SigtermAndSigintStopWithACheckpoint) {
  for (const int signal : {SIGTERM, SIGINT}) {
    const fs::path out = dir() / ("run" + std::to_string(signal));
    const int status = interrupt(long_train(out), out, 300, signal);
    ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
    EXPECT_EQ(WEXITSTATUS(status), signal == SIGTERM ? 143 : 130);
    const std::string err = read_text(dir() / "child.stderr");
    EXPECT_THAT(err, HasSubstr("stopped by"));
    EXPECT_THAT(err, HasSubstr("--resume " + out.string()));
    // The checkpoint is at the iteration of the last metrics row: nothing logged is lost.
    const std::int64_t logged = last_logged_iteration(out / "metrics.csv");
    EXPECT_GE(logged, 300);
    EXPECT_LT(logged, 3000);
    ASSERT_TRUE(fs::exists(out / ("checkpoint-" + std::to_string(logged) + ".gckpt")));
    EXPECT_EQ(load_checkpoint(resolve_checkpoint(out)).iteration(), logged);
    EXPECT_FALSE(fs::exists(out / "gladius.lock"));
  }
}

TEST_F(RunLifecycle, TheSameSignalTwiceStopsAtOnce) {
  // One chunk for the whole run, so the first signal's stop cannot come before the second.
  const fs::path out = dir() / "run";
  std::vector<std::string> args = long_train(out);
  *std::find(args.begin(), args.end(), "--log-every") = "--checkpoint-minutes";  // 20 minutes
  *(std::find(args.begin(), args.end(), "--checkpoint-every") + 1) = "3000";
  args.insert(args.end(), {"--log-every", "3000"});
  Gladius child(args, dir() / "child.stdout", dir() / "child.stderr");
  ASSERT_GT(child.pid(), 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  // run.json is written just before the handlers are installed, and training takes seconds.
  while (!fs::exists(out / "run.json") && child.running() &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  child.signal(SIGINT);
  // Signals of one kind do not queue: the second must come after the first was handled.
  while (read_text(dir() / "child.stderr").find("stopping after") == std::string::npos &&
         child.running() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(child.running()) << "the first signal did not wait for the chunk to end";
  child.signal(SIGINT);
  const int status = child.wait();
  ASSERT_TRUE(WIFSIGNALED(status)) << read_text(dir() / "child.stderr");
  EXPECT_EQ(WTERMSIG(status), SIGINT);
  EXPECT_TRUE(checkpoint_names(out).empty());
}

TEST_F(RunLifecycle, ResumeEqualsTheUninterruptedRunBitForBit) {
  const fs::path whole = dir() / "whole";
  {
    std::vector<std::string> args = long_train(whole);
    Gladius child(args, dir() / "whole.stdout", dir() / "whole.stderr");
    ASSERT_EQ(child.wait(), 0) << read_text(dir() / "whole.stderr");
  }
  // Stopped by SIGTERM (a checkpoint at the stop), and killed by SIGKILL (the run resumes from
  // its last periodic checkpoint; the rows logged after it are dropped, the lock taken over).
  for (const int signal : {SIGTERM, SIGKILL}) {
    SCOPED_TRACE(signal);
    const fs::path out = dir() / ("cut" + std::to_string(signal));
    interrupt(long_train(out), out, signal == SIGTERM ? 700 : 1300, signal);
    const std::int64_t resumed_from = load_checkpoint(resolve_checkpoint(out)).iteration();
    EXPECT_GT(resumed_from, 0);
    EXPECT_LT(resumed_from, 3000);
    // A write cut off mid-line, as a kill during a metrics write leaves.
    if (signal == SIGKILL) std::ofstream(out / "metrics.csv", std::ios::app) << "3000,0,1";
    Gladius resumed({"train", "--resume", out.string()}, dir() / "resume.stdout",
                    dir() / "resume.stderr");
    ASSERT_EQ(resumed.wait(), 0) << read_text(dir() / "resume.stderr");
    const std::string said = read_text(dir() / "resume.stdout");
    EXPECT_THAT(said, HasSubstr("resuming " + out.string() + " from iteration " +
                                std::to_string(resumed_from)));
    if (signal == SIGKILL) {
      EXPECT_THAT(said, HasSubstr("taking over"));
    }
    EXPECT_EQ(read_text(out / "checkpoint-3000.gckpt"), read_text(whole / "checkpoint-3000.gckpt"))
        << "the final checkpoints differ";
    EXPECT_EQ(metrics_without_timing(out / "metrics.csv"),
              metrics_without_timing(whole / "metrics.csv"));
    EXPECT_EQ(run_record_without_invocation(out / "run.json"),
              run_record_without_invocation(whole / "run.json"));
    // The same latest 3 kept: the stop's extra checkpoint has been pruned like any other.
    EXPECT_EQ(checkpoint_names(out), checkpoint_names(whole));
  }
}

TEST_F(RunLifecycle, CqlResumesBitForBit) {
  auto args = [&](const fs::path& out) {
    return std::vector<std::string>{"train",        "--algo",
                                    "cql",          "--dataset",
                                    data_.string(), "--out",
                                    out.string(),   "--hidden",
                                    "32,32",        "--batch",
                                    "128",          "--iters",
                                    "3000",         "--log-every",
                                    "20",           "--checkpoint-every",
                                    "400",          "--target-update-every",
                                    "300"};
  };
  const fs::path whole = dir() / "whole", cut = dir() / "cut";
  {
    Gladius child(args(whole), dir() / "whole.stdout", dir() / "whole.stderr");
    ASSERT_EQ(child.wait(), 0) << read_text(dir() / "whole.stderr");
  }
  interrupt(args(cut), cut, 500, SIGTERM);
  const CliResult r = run("train --resume " + quoted(cut));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_text(cut / "checkpoint-3000.gckpt"), read_text(whole / "checkpoint-3000.gckpt"));
  EXPECT_EQ(metrics_without_timing(cut / "metrics.csv"),
            metrics_without_timing(whole / "metrics.csv"));
}

TEST_F(RunLifecycle, OptiDiceResumesBitForBit) {
  // Checkpoints every 250 iterations and logs every 20: most checkpoints fall between two log
  // points, holding metric sums not read yet.
  auto args = [&](const fs::path& out) {
    return std::vector<std::string>{"train",
                                    "--algo",
                                    "optidice",
                                    "--dataset",
                                    data_.string(),
                                    "--out",
                                    out.string(),
                                    "--hidden",
                                    "32,32",
                                    "--batch",
                                    "128",
                                    "--iters",
                                    "3000",
                                    "--log-every",
                                    "20",
                                    "--checkpoint-every",
                                    "250",
                                    "--keep-checkpoints",
                                    "0",
                                    "--seeds",
                                    "2"};
  };
  const fs::path whole = dir() / "whole", cut = dir() / "cut", between = dir() / "between";
  {
    Gladius child(args(whole), dir() / "whole.stdout", dir() / "whole.stderr");
    ASSERT_EQ(child.wait(), 0) << read_text(dir() / "whole.stderr");
  }
  // Stopped by SIGTERM, at the end of whichever chunk it lands in.
  interrupt(args(cut), cut, 500, SIGTERM);
  CliResult r = run("train --resume " + quoted(cut));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_text(cut / "checkpoint-3000.gckpt"), read_text(whole / "checkpoint-3000.gckpt"));
  EXPECT_EQ(metrics_without_timing(cut / "metrics.csv"),
            metrics_without_timing(whole / "metrics.csv"));

  // The folder a run killed after iteration 760 leaves: checkpoint 750 (between the rows of 740
  // and 760) the latest, the metrics running beyond it.
  fs::create_directories(between);
  for (const char* name : {"run.json", "metrics.csv"}) fs::copy_file(whole / name, between / name);
  for (const std::string& name : checkpoint_names(whole)) {
    const std::int64_t iteration = load_checkpoint(whole / name).iteration();
    if (iteration <= 750) fs::copy_file(whole / name, between / name);
  }
  const Checkpoint latest = load_checkpoint(resolve_checkpoint(between));
  ASSERT_EQ(latest.iteration(), 750);
  ASSERT_EQ(latest.state.metric_sums.size(), 2u * kNumMetrics);
  EXPECT_NE(latest.state.metric_sums[kDescentSteps], 0.0f) << "no metric sums to carry over";
  r = run("train --resume " + quoted(between));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("from iteration 750 of 3000"));
  EXPECT_EQ(read_text(between / "checkpoint-3000.gckpt"),
            read_text(whole / "checkpoint-3000.gckpt"));
  EXPECT_EQ(metrics_without_timing(between / "metrics.csv"),
            metrics_without_timing(whole / "metrics.csv"));
  EXPECT_EQ(checkpoint_names(between), checkpoint_names(whole));
}

TEST_F(RunLifecycle, ResumeOfJsonlMetricsWithEvaluationEqualsTheUninterruptedRun) {
  // A CartPole dataset, so that the evaluation (its own random draws) runs too.
  const fs::path cartpole = dir() / "cartpole";
  ASSERT_EQ(run("collect --env CartPole-v1 --behavior random --transitions 3000 "
                "--random-transitions 0 --out " +
                quoted(cartpole))
                .exit_code,
            0);
  auto train = [&](const fs::path& out) {
    return "train --dataset " + quoted(cartpole) + " --out " + quoted(out) +
           " --hidden 16 --batch 64 --xi-steps 2 --iters 200 --log-every 10 --checkpoint-every 50"
           " --metrics-format jsonl --env CartPole-v1 --eval-every 25 --eval-episodes 2 --seeds 2";
  };
  const fs::path whole = dir() / "whole", cut = dir() / "cut";
  ASSERT_EQ(run(train(whole)).exit_code, 0);
  ASSERT_EQ(run(train(cut)).exit_code, 0);
  // The state a run killed just after iteration 150 leaves: checkpoint 100 the latest, the
  // metrics running beyond it.
  fs::remove(cut / "checkpoint-200.gckpt");
  fs::remove(cut / "checkpoint-150.gckpt");
  ASSERT_EQ(load_checkpoint(resolve_checkpoint(cut)).iteration(), 100);
  const CliResult r = run("train --resume " + quoted(cut));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("from iteration 100 of 200"));
  EXPECT_EQ(read_text(cut / "checkpoint-200.gckpt"), read_text(whole / "checkpoint-200.gckpt"));
  // Every JSONL row, without the timings, in the same order.
  auto rows = [](const fs::path& file) {
    std::vector<std::string> kept;
    std::istringstream in(read_text(file));
    std::string line;
    while (std::getline(in, line)) {
      nlohmann::json row = nlohmann::json::parse(line);
      row.erase("it_per_s");
      row.erase("elapsed_s");
      kept.push_back(row.dump());
    }
    return kept;
  };
  const std::vector<std::string> expected = rows(whole / "metrics.jsonl");
  EXPECT_EQ(rows(cut / "metrics.jsonl"), expected);
  EXPECT_EQ(expected.size(), 2u * (20 + 4));  // log points and the evaluation points between
  EXPECT_THAT(read_text(cut / "metrics.jsonl"), HasSubstr("\"eval_return\":"));
}

// An evaluation that runs on a host thread beside the training (--eval-overlap on, the default
// with CUDA) writes its row at the next log point, checkpoint or stop: the metrics are those of
// evaluating in place, and a run stopped by SIGTERM while an evaluation runs resumes to them too.
TEST_F(RunLifecycle, EvaluationBesideTheTrainingWritesTheSameRows) {
  const fs::path cartpole = dir() / "cartpole";
  ASSERT_EQ(run("collect --env CartPole-v1 --behavior heuristic:0.3 --transitions 4000 "
                "--random-transitions 1000 --out " +
                quoted(cartpole))
                .exit_code,
            0);
  auto train = [&](const fs::path& out, const std::string& overlap) {
    std::vector<std::string> args = long_train(out, cartpole);
    args.insert(args.end(), {"--env", "CartPole-v1", "--eval-every", "20", "--eval-episodes", "3",
                             "--eval-overlap", overlap});
    return args;
  };
  const fs::path in_place = dir() / "in_place", beside = dir() / "beside", cut = dir() / "cut";
  for (const auto& [out, overlap] : {std::pair{in_place, "off"}, std::pair{beside, "on"}}) {
    Gladius child(train(out, overlap), dir() / "whole.stdout", dir() / "whole.stderr");
    ASSERT_EQ(child.wait(), 0) << read_text(dir() / "whole.stderr");
  }
  const std::vector<std::string> expected = metrics_without_timing(in_place / "metrics.csv");
  EXPECT_EQ(metrics_without_timing(beside / "metrics.csv"), expected);
  EXPECT_EQ(read_text(beside / "checkpoint-3000.gckpt"),
            read_text(in_place / "checkpoint-3000.gckpt"));
  // The header and 150 log points, two replicas each, every one evaluated (so every checkpoint,
  // the stop's too, falls where an evaluation has just begun).
  ASSERT_EQ(expected.size(), 1u + 2u * 150u);
  for (std::size_t i = 1; i < expected.size(); ++i) {
    EXPECT_FALSE(expected[i].ends_with(",,,")) << "no eval_return in row " << i;
  }
  // Stopped by SIGTERM at some log point past 700, then resumed evaluating in place: the file
  // holds every row to the stop's checkpoint (its own row included), and the resumed run the
  // rest.
  const int status = interrupt(train(cut, "on"), cut, 700, SIGTERM);
  EXPECT_EQ(WEXITSTATUS(status), 143);
  Gladius resumed({"train", "--resume", cut.string(), "--eval-overlap", "off"},
                  dir() / "resume.stdout", dir() / "resume.stderr");
  ASSERT_EQ(resumed.wait(), 0) << read_text(dir() / "resume.stderr");
  EXPECT_EQ(metrics_without_timing(cut / "metrics.csv"), expected);
  EXPECT_EQ(read_text(cut / "checkpoint-3000.gckpt"),
            read_text(in_place / "checkpoint-3000.gckpt"));
}

// --resume DIR --iters N trains a finished run on to iteration N: the same checkpoint and
// metrics as a run started with --iters N, and run.json says the new end (so a second stop and
// resume before the extension's first checkpoint goes on to it too).
TEST_F(RunLifecycle, AFinishedRunTrainsOnToALargerIterationCount) {
  auto args = [&](const fs::path& out, const char* iters) {
    return small_train(out) + "--seeds 2 --log-every 10 --checkpoint-every 20 --iters " + iters;
  };
  const fs::path whole = dir() / "whole", out = dir() / "out";
  ASSERT_EQ(run(args(whole, "100")).exit_code, 0);
  ASSERT_EQ(run(args(out, "40")).exit_code, 0);
  CliResult r = run("train --resume " + quoted(out) + " --iters 60");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("resuming " + out.string() + " from iteration 40 of 60"));
  EXPECT_THAT(read_text(out / "run.json"), HasSubstr("\"to_iterations\": 60"));
  // Stopped again as if killed before the extension's first checkpoint: run.json holds the new
  // end, the latest checkpoint the old one, and the run still goes on.
  ASSERT_EQ(run("train --resume " + quoted(out) + " --iters 100").exit_code, 0);
  fs::remove(out / "checkpoint-100.gckpt");
  fs::remove(out / "checkpoint-80.gckpt");
  r = run("train --resume " + quoted(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("from iteration 60 of 100"));
  EXPECT_EQ(read_text(out / "checkpoint-100.gckpt"), read_text(whole / "checkpoint-100.gckpt"))
      << "the final checkpoints differ";
  EXPECT_EQ(metrics_without_timing(out / "metrics.csv"),
            metrics_without_timing(whole / "metrics.csv"));
  // Not beyond the latest checkpoint; and the other flags stay refused beside it.
  r = run("train --resume " + quoted(out) + " --iters 100");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--iters 100 is not beyond its latest checkpoint"));
  r = run("train --resume " + quoted(out) + " --iters 200 --batch 32");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--batch cannot be given with it"));
}

TEST_F(RunLifecycle, ResumeRefusals) {
  // No run there.
  CliResult r = run("train --resume " + quoted(dir() / "nothing"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("no such run folder"));
  // A flag beside --resume.
  const fs::path out = dir() / "run";
  ASSERT_EQ(run(small_train(out) + "--iters 20 --log-every 10").exit_code, 0);
  r = run("train --resume " + quoted(out) + " --lr-q 1e-3");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("--lr-q cannot be given with it"));
  // A finished run.
  r = run("train --resume " + quoted(out));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("the run is complete"));
  // A latest checkpoint of another run (other settings): refused, the metrics untouched.
  const fs::path mixed = dir() / "mixed", other = dir() / "other";
  ASSERT_EQ(run(small_train(mixed) + "--iters 40 --log-every 10 --checkpoint-every 10").exit_code,
            0);
  ASSERT_EQ(run(small_train(other) + "--iters 40 --log-every 10 --checkpoint-every 10 --lr-q 1e-3")
                .exit_code,
            0);
  fs::remove(mixed / "checkpoint-40.gckpt");
  fs::copy_file(other / "checkpoint-30.gckpt", mixed / "checkpoint-30.gckpt",
                fs::copy_options::overwrite_existing);
  const std::string metrics = read_text(mixed / "metrics.csv");
  r = run("train --resume " + quoted(mixed));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("checkpoint-30.gckpt holds other settings than run.json"));
  EXPECT_EQ(read_text(mixed / "metrics.csv"), metrics);
  // A run stopped before its first checkpoint.
  const fs::path empty = dir() / "empty";
  ASSERT_EQ(run(small_train(empty) + "--iters 20 --log-every 10").exit_code, 0);
  for (const std::string& name : checkpoint_names(empty)) fs::remove(empty / name);
  r = run("train --resume " + quoted(empty));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("wrote no checkpoint"));
  // Neither --dataset nor --resume.
  r = run("train --out " + quoted(out));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--dataset is required"));
}

TEST_F(RunLifecycle, DivergenceStopsKeepingTheLastGoodCheckpoint) {
  // A Q step size this large blows Q up: with 1e10 its loss is NaN at iteration 2; with 1e6 an
  // Adam moment overflows while the logged losses are still finite, which the check of the
  // networks before each checkpoint catches.
  for (const std::string lr : {"1e10", "1e6"}) {
    SCOPED_TRACE(lr);
    const fs::path out = dir() / ("run" + lr);
    const CliResult r = run(small_train(out) +
                            "--iters 200 --log-every 1 --checkpoint-every 1 --keep-checkpoints 0 "
                            "--lr-xi 1e-3 --lr-q " +
                            lr);
    ASSERT_NE(r.exit_code, 0) << r.out;
    EXPECT_EQ(r.err_lines(), 1) << r.err;
    EXPECT_THAT(r.err, HasSubstr("training diverged"));
    EXPECT_THAT(r.err, HasSubstr("iteration"));
    EXPECT_THAT(r.err, HasSubstr("replica 0's"));
    EXPECT_THAT(r.err, HasSubstr("lower --lr-q"));
    if (lr == "1e10") {
      EXPECT_THAT(r.err, HasSubstr("at iteration 2: replica 0's descent_loss is"));
    }
    const std::vector<std::string> kept = checkpoint_names(out);
    ASSERT_FALSE(kept.empty()) << r.err;
    EXPECT_THAT(r.err,
                HasSubstr("the last good checkpoint is " + resolve_checkpoint(out).string()));
    // Every checkpoint left loads: none holds a non-finite value.
    for (const std::string& name : kept) EXPECT_NO_THROW(load_checkpoint(out / name)) << name;
  }
}

TEST_F(RunLifecycle, TabularDoesNotOverwriteWithoutForce) {
  const std::string before = read_text(data_ / "q_star.csv");
  const CliResult r = run("tabular --out " + quoted(data_) + " --episodes 300 --seed 5");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(r.err_lines(), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("already holds a dataset"));
  EXPECT_THAT(r.err, HasSubstr("--force"));
  EXPECT_EQ(read_text(data_ / "q_star.csv"), before);
  const CliResult forced =
      run("tabular --out " + quoted(data_) + " --episodes 300 --seed 5 --force");
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_NE(read_text(data_ / "q_star.csv"), before);
}

}  // namespace
}  // namespace gladius
