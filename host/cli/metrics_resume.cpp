#include "host/cli/metrics_resume.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "host/core/atomic_file.hpp"
#include "host/core/input_file.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

// Far beyond any run's metrics (a row per replica per log interval), still a bound on memory.
constexpr std::uintmax_t kMaxMetricsBytes = std::uintmax_t{16} << 30;

[[noreturn]] void fail(const fs::path& file, std::size_t line, const std::string& what) {
  throw std::runtime_error(file.string() + " line " + std::to_string(line) + ": " + what +
                           "; the metrics file does not belong to this run, so it cannot be "
                           "resumed");
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

std::int64_t parse_iteration(const std::string& text, const fs::path& file, std::size_t line) {
  std::int64_t v = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (error != std::errc() || end != text.data() + text.size() || v < 0) {
    fail(file, line, "its iteration '" + text + "' is not a non-negative integer");
  }
  return v;
}

double parse_elapsed(const std::string& text) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    return used == text.size() && std::isfinite(v) ? v : 0.0;
  } catch (const std::exception&) {
    return 0.0;
  }
}

}  // namespace

MetricsResumePoint truncate_metrics_after(const fs::path& file, bool jsonl,
                                          const std::string& csv_header, std::int64_t iteration) {
  const std::string text = read_input_file(file, "metrics file", kMaxMetricsBytes);
  MetricsResumePoint point;
  std::string kept;
  std::size_t start = 0, number = 0;
  std::size_t elapsed_column = std::string::npos;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    ++number;
    if (end == std::string::npos) {  // cut off mid-line by the interruption
      ++point.rows_dropped;
      break;
    }
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    if (!jsonl && number == 1) {
      if (line + "\n" != csv_header) {
        fail(file, number, "its header differs from the one this run writes");
      }
      const std::vector<std::string> names = split_csv(line);
      elapsed_column = static_cast<std::size_t>(std::find(names.begin(), names.end(), "elapsed_s") -
                                                names.begin());
      kept += line + "\n";
      continue;
    }
    std::int64_t row_iteration = 0;
    double elapsed = 0;
    if (jsonl) {
      nlohmann::json row;
      try {
        row = nlohmann::json::parse(line);
      } catch (const nlohmann::json::exception&) {
        fail(file, number, "it is not a JSON object");
      }
      if (!row.is_object() || !row.contains("iteration") || !row["iteration"].is_number_integer() ||
          row["iteration"].get<std::int64_t>() < 0) {
        fail(file, number, "it has no non-negative integer \"iteration\"");
      }
      row_iteration = row["iteration"].get<std::int64_t>();
      if (row.contains("elapsed_s") && row["elapsed_s"].is_number()) {
        elapsed = row["elapsed_s"].get<double>();
      }
    } else {
      const std::vector<std::string> cells = split_csv(line);
      if (cells.empty()) fail(file, number, "it is empty");
      row_iteration = parse_iteration(cells[0], file, number);
      if (elapsed_column < cells.size()) elapsed = parse_elapsed(cells[elapsed_column]);
    }
    if (row_iteration > iteration) {
      ++point.rows_dropped;
      continue;
    }
    ++point.rows_kept;
    point.elapsed_s = std::max(point.elapsed_s, elapsed);
    kept += line + "\n";
  }
  if (!jsonl && number == 0) fail(file, 1, "it is empty, without its header");
  write_file_atomically(file, kept);
  return point;
}

}  // namespace gladius::cli
