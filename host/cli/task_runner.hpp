// Runs a set of driver subcommands as child processes, several side by side, each once the
// tasks it depends on have finished, and stops everything at the first failure.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace gladius::cli {

struct Task {
  std::string name;                // "CartPole-v1/paper": how messages and the status line name it
  std::vector<std::string> args;   // the subcommand and its options (argv[1..])
  std::filesystem::path log;       // the child's stdout and stderr
  std::vector<std::size_t> after;  // indices of the tasks that must succeed first
  // Where its progress can be read while it runs: a training run's metrics.csv and its total
  // iterations (metrics empty for a task without one).
  std::filesystem::path metrics;
  std::int64_t iterations = 0;
};

using Clock = std::chrono::steady_clock;

// Told what happens while the tasks run; the status line lives behind this.
class TaskObserver {
 public:
  virtual ~TaskObserver() = default;
  virtual void started(const Task& task) = 0;
  virtual void finished(const Task& task, double seconds) = 0;
  // Called a few times a second with the indices of the running tasks and when each started.
  virtual void tick(const std::vector<Task>& tasks,
                    const std::vector<std::pair<std::size_t, Clock::time_point>>& running,
                    std::size_t waiting, std::size_t done) = 0;
};

// Runs every task of `tasks` through `program`, at most `jobs` at once, in list order among the
// tasks that are ready. `environment` is added to each child's. Returns each task's wall time
// in seconds. When a task fails, the running ones are terminated and a std::runtime_error names
// the failed task, how it ended, the last line of its log and the log's path. SIGINT and SIGTERM
// stop the running children likewise.
std::vector<double> run_tasks(const std::string& program, const std::vector<Task>& tasks, int jobs,
                              const std::vector<std::pair<std::string, std::string>>& environment,
                              TaskObserver& observer);

// The last non-empty line of a text file that is still being written ("" when none yet).
std::string last_line(const std::filesystem::path& file);

}  // namespace gladius::cli
