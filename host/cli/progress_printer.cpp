#include "host/cli/progress_printer.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace gladius::cli {
namespace {

// The leading integer of `text` (a metrics row or "steps N ..."), if it starts with one.
std::optional<std::int64_t> leading_integer(const std::string& text) {
  std::int64_t value = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (r.ec != std::errc{} || r.ptr == text.data()) return std::nullopt;
  return value;
}

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

std::optional<std::int64_t> latest_iteration(const std::filesystem::path& metrics_csv) {
  // A row is written whole and flushed at once, so the last line is complete but for a rare
  // read in the middle of a write; a row cut there fails to parse or reads a smaller
  // iteration, and the next tick reads it whole.
  return leading_integer(last_line(metrics_csv));
}

std::string format_duration(double seconds) {
  const auto s = static_cast<long long>(std::llround(std::max(0.0, seconds)));
  char text[32];
  if (s < 60) {
    std::snprintf(text, sizeof text, "%llds", s);
  } else if (s < 3600) {
    std::snprintf(text, sizeof text, "%lldm%02llds", s / 60, s % 60);
  } else {
    std::snprintf(text, sizeof text, "%lldh%02lldm", s / 3600, (s % 3600) / 60);
  }
  return text;
}

void ProgressPrinter::started(const Task& task) {
  out_ << "started  " << task.name << " (log " << task.log.string() << ")\n" << std::flush;
}

void ProgressPrinter::finished(const Task& task, double seconds) {
  out_ << "finished " << task.name << " in " << format_duration(seconds) << "\n" << std::flush;
}

void ProgressPrinter::tick(const std::vector<Task>& tasks,
                           const std::vector<std::pair<std::size_t, Clock::time_point>>& running,
                           std::size_t waiting, std::size_t done) {
  const Clock::time_point now = Clock::now();
  // Iterations are read every tick, so that the first one of each run is caught early.
  std::ostringstream line;
  std::optional<double> eta;
  bool eta_unknown = false;
  std::size_t shown = 0;
  for (const auto& [index, started_at] : running) {
    const Task& task = tasks[index];
    line << (shown++ ? ", " : "") << task.name << ' ';
    if (task.metrics.empty()) {
      // PPO prints "steps N ..." per rollout; collect prints nothing until a part is done.
      const std::string tail = last_line(task.log);
      if (tail.rfind("steps ", 0) == 0) {
        if (auto steps = leading_integer(tail.substr(6))) line << *steps << " steps ";
      }
      line << format_duration(seconds_between(started_at, now));
      eta_unknown = true;
      continue;
    }
    const std::optional<std::int64_t> iteration = latest_iteration(task.metrics);
    if (!iteration) {
      line << "loading";
      eta_unknown = true;
      continue;
    }
    auto [seen, inserted] = first_seen_.try_emplace(task.name, FirstSeen{*iteration, now});
    line << *iteration << '/' << task.iterations;
    const double dt = seconds_between(seen->second.at, now);
    const std::int64_t di = *iteration - seen->second.iteration;
    if (inserted || di <= 0 || dt <= 0) {
      eta_unknown = true;
      continue;
    }
    const double rate = static_cast<double>(di) / dt;
    line << ' ' << static_cast<long long>(std::llround(rate)) << " it/s";
    const double left = static_cast<double>(task.iterations - *iteration) / rate;
    eta = std::max(eta.value_or(0.0), left);
  }
  if (last_print_ && seconds_between(*last_print_, now) < interval_) return;
  last_print_ = now;
  out_ << '[' << format_duration(seconds_between(begin_, now)) << "] " << line.str() << " | "
       << running.size() << " going, " << waiting << " waiting, " << done << " done";
  // The ETA of the runs going now; runs still loading or waiting can only add to it.
  if (eta) out_ << " | ETA " << (eta_unknown || waiting > 0 ? ">= " : "") << format_duration(*eta);
  out_ << "\n" << std::flush;
}

}  // namespace gladius::cli
