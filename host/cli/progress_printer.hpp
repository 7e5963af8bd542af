// The terminal side of run_tasks: a line when a task starts or ends, and every few seconds one
// status line naming the runs that are going, the latest iteration of each (read from its
// metrics.csv), its iterations per second and an estimate of when the last one ends.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <ostream>
#include <string>

#include "host/cli/task_runner.hpp"

namespace gladius::cli {

// The iteration of the last row of a training run's metrics.csv; nullopt before the first row.
std::optional<std::int64_t> latest_iteration(const std::filesystem::path& metrics_csv);

// "45s", "3m07s", "1h02m".
std::string format_duration(double seconds);

class ProgressPrinter : public TaskObserver {
 public:
  ProgressPrinter(std::ostream& out, double interval_seconds)
      : out_(out), interval_(interval_seconds) {}
  void started(const Task& task) override;
  void finished(const Task& task, double seconds) override;
  void tick(const std::vector<Task>& tasks,
            const std::vector<std::pair<std::size_t, Clock::time_point>>& running,
            std::size_t waiting, std::size_t done) override;

 private:
  // The first iteration seen for a run and when, so that its rate includes evaluation time (as
  // its ETA must) and excludes the dataset load before its first row.
  struct FirstSeen {
    std::int64_t iteration;
    Clock::time_point at;
  };
  std::ostream& out_;
  double interval_;
  Clock::time_point begin_ = Clock::now();
  std::optional<Clock::time_point> last_print_;
  std::map<std::string, FirstSeen> first_seen_;
};

}  // namespace gladius::cli
