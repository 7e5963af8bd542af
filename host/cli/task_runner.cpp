#include "host/cli/task_runner.hpp"

#include <algorithm>
#include <csignal>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <thread>

#include "host/cli/child_process.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

volatile std::sig_atomic_t g_stop_signal = 0;

void record_stop_signal(int signal) {
  g_stop_signal = signal;
}

// Catches SIGINT and SIGTERM while the tasks run, so that the children are stopped rather than
// left running without their parent; the previous handlers come back afterwards.
class StopSignals {
 public:
  StopSignals() {
    g_stop_signal = 0;
    struct sigaction action {};
    action.sa_handler = record_stop_signal;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &old_int_);
    sigaction(SIGTERM, &action, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

enum class State { kWaiting, kRunning, kDone };

}  // namespace

std::string last_line(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return "";
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff take = std::min<std::streamoff>(size, 4096);
  in.seekg(size - take);
  std::string tail(static_cast<std::size_t>(take), '\0');
  in.read(tail.data(), take);
  while (!tail.empty() && (tail.back() == '\n' || tail.back() == '\r' || tail.back() == ' ')) {
    tail.pop_back();
  }
  const auto newline = tail.find_last_of("\r\n");
  return newline == std::string::npos ? tail : tail.substr(newline + 1);
}

std::vector<double> run_tasks(const std::string& program, const std::vector<Task>& tasks, int jobs,
                              const std::vector<std::pair<std::string, std::string>>& environment,
                              TaskObserver& observer) {
  if (jobs < 1) throw std::invalid_argument("--jobs must be at least 1");
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    for (std::size_t d : tasks[i].after) {
      if (d >= i) throw std::logic_error("task " + tasks[i].name + " depends on a later task");
    }
  }
  const StopSignals stop_signals;
  std::vector<State> state(tasks.size(), State::kWaiting);
  std::vector<double> seconds(tasks.size(), 0.0);
  // Declared after everything the error messages read: on a throw the children are terminated
  // and reaped first.
  std::vector<std::unique_ptr<ChildProcess>> children(tasks.size());
  std::vector<Clock::time_point> start(tasks.size());
  std::size_t done = 0;
  std::size_t running = 0;
  while (done < tasks.size()) {
    if (g_stop_signal != 0) {
      throw std::runtime_error(std::string("stopped by ") + strsignal(g_stop_signal) +
                               "; the runs that were going have been terminated");
    }
    for (std::size_t i = 0; i < tasks.size() && running < static_cast<std::size_t>(jobs); ++i) {
      if (state[i] != State::kWaiting) continue;
      const bool ready = std::all_of(tasks[i].after.begin(), tasks[i].after.end(),
                                     [&](std::size_t d) { return state[d] == State::kDone; });
      if (!ready) continue;
      children[i] =
          std::make_unique<ChildProcess>(program, tasks[i].args, tasks[i].log, environment);
      start[i] = Clock::now();
      state[i] = State::kRunning;
      ++running;
      observer.started(tasks[i]);
    }
    std::vector<std::pair<std::size_t, Clock::time_point>> going;
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      if (state[i] != State::kRunning) continue;
      const std::optional<ExitStatus> status = children[i]->poll();
      if (!status) {
        going.emplace_back(i, start[i]);
        continue;
      }
      seconds[i] = std::chrono::duration<double>(Clock::now() - start[i]).count();
      if (!status->success()) {
        const std::string tail = last_line(tasks[i].log);
        throw std::runtime_error("run " + tasks[i].name + " failed (" + status->describe() +
                                 (tail.empty() ? "" : ": " + tail) + "); see " +
                                 tasks[i].log.string());
      }
      state[i] = State::kDone;
      children[i].reset();
      --running;
      ++done;
      observer.finished(tasks[i], seconds[i]);
    }
    if (done == tasks.size()) break;
    const std::size_t waiting = tasks.size() - done - going.size();
    observer.tick(tasks, going, waiting, done);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return seconds;
}

}  // namespace gladius::cli
