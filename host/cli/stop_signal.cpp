#include "host/cli/stop_signal.hpp"

#include <unistd.h>

#include <csignal>
#include <cstring>

namespace gladius::cli {
namespace {

volatile std::sig_atomic_t g_requested = 0;

// Async-signal-safe: a flag, write(2), and for a repeated signal the default action.
void on_stop_signal(int signal) {
  if (g_requested == signal) {
    std::signal(signal, SIG_DFL);
    std::raise(signal);
    return;
  }
  if (g_requested != 0) return;  // the other signal after the first: the stop is under way
  g_requested = signal;
  static const char kMessage[] =
      "gladius: stopping after the current chunk of iterations, with a checkpoint; send the same "
      "signal again to stop at once\n";
  const ssize_t ignored = ::write(STDERR_FILENO, kMessage, sizeof(kMessage) - 1);
  (void)ignored;
}

struct sigaction g_old_int {};
struct sigaction g_old_term {};

}  // namespace

StopSignalScope::StopSignalScope() {
  g_requested = 0;
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  // SA_RESTART: a signal never fails a read or write under way with EINTR.
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, &g_old_int);
  sigaction(SIGTERM, &action, &g_old_term);
}

StopSignalScope::~StopSignalScope() {
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

int StopSignalScope::requested() {
  return g_requested;
}

}  // namespace gladius::cli
