// A graceful stop on SIGINT or SIGTERM (DESIGN.md section 13): the first signal only asks the
// run to stop, so the training loop finishes its chunk, writes a checkpoint and leaves; the same
// signal again ends the process at once, as the default action would.
#pragma once

#include <stdexcept>
#include <string>

namespace gladius::cli {

// Installs the handlers for its lifetime; the previous ones come back afterwards. One at a time.
class StopSignalScope {
 public:
  StopSignalScope();
  ~StopSignalScope();
  StopSignalScope(const StopSignalScope&) = delete;
  StopSignalScope& operator=(const StopSignalScope&) = delete;

  // The signal that asked for the stop (SIGINT or SIGTERM), or 0 while none has come.
  static int requested();
};

// Thrown once a stopped run has saved what it needs; main() prints the message and exits with
// 128 + the signal's number (130 for SIGINT, 143 for SIGTERM), as a shell reports a process
// killed by that signal.
class StoppedBySignal : public std::runtime_error {
 public:
  StoppedBySignal(int signal, const std::string& message)
      : std::runtime_error(message), signal_(signal) {}
  int signal() const { return signal_; }
  int exit_code() const { return 128 + signal_; }

 private:
  int signal_;
};

}  // namespace gladius::cli
