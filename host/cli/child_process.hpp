// A child process of the driver, started without a shell: its stdout and stderr go to one log
// file and its stdin reads /dev/null, so a child can never wait on the terminal.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace gladius::cli {

// How a child ended: its exit code, or the signal that killed it.
struct ExitStatus {
  int code = 0;
  int signal = 0;  // 0 when it exited
  bool success() const { return signal == 0 && code == 0; }
  // "exit code 3" or "killed by signal 9 (Killed)".
  std::string describe() const;
};

// The running executable's own path (Linux: /proc/self/exe), so that a command can run other
// subcommands of the same build. Throws std::runtime_error when it cannot be read.
std::filesystem::path current_executable();

class ChildProcess {
 public:
  // Starts `program` with `args` (argv[1..]). A program without a '/' is looked up in PATH.
  // `environment` entries NAME=VALUE replace or add to the driver's own environment. The log
  // is created or truncated. Throws std::runtime_error naming the program or the log.
  ChildProcess(const std::string& program, const std::vector<std::string>& args,
               const std::filesystem::path& log,
               const std::vector<std::pair<std::string, std::string>>& environment = {});
  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&&) = delete;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  // A child still running is terminated and reaped: none outlives its owner.
  ~ChildProcess();

  // The exit status once the child has ended; nullopt while it runs. Never blocks.
  std::optional<ExitStatus> poll();
  // Blocks until the child has ended.
  ExitStatus wait();
  // Sends SIGTERM (the child's own handlers may clean up); wait() reaps it.
  void terminate();
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  std::optional<ExitStatus> status_;
};

}  // namespace gladius::cli
