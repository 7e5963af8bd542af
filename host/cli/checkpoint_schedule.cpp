#include "host/cli/checkpoint_schedule.hpp"

#include <algorithm>
#include <charconv>
#include <regex>
#include <stdexcept>
#include <string>
#include <utility>

namespace gladius::cli {

namespace fs = std::filesystem;

std::int64_t default_checkpoint_every(std::int64_t iterations, std::int64_t log_every) {
  const std::int64_t tenth = std::max<std::int64_t>(1, iterations / 10 + (iterations % 10 != 0));
  if (log_every < 1) return tenth;
  // No overflow: the result is at most max(log_every, 2 * tenth).
  return (tenth / log_every + (tenth % log_every != 0)) * log_every;
}

bool CheckpointSchedule::due(std::int64_t previous, std::int64_t iteration,
                             double seconds_since_last) const {
  if (seconds_since_last >= policy_.max_seconds) return true;
  return policy_.every > 0 && previous / policy_.every != iteration / policy_.every;
}

fs::path checkpoint_file(const fs::path& dir, std::int64_t iteration) {
  return dir / ("checkpoint-" + std::to_string(iteration) + ".gckpt");
}

std::vector<fs::path> list_checkpoints(const fs::path& dir) {
  static const std::regex kName(R"(checkpoint-(\d{1,18})\.gckpt)");
  std::vector<std::pair<std::int64_t, fs::path>> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    std::smatch m;
    if (!std::regex_match(name, m, kName) || !entry.is_regular_file(ec)) continue;
    std::int64_t iteration = 0;
    const std::string digits = m[1].str();
    std::from_chars(digits.data(), digits.data() + digits.size(), iteration);
    found.emplace_back(iteration, entry.path());
  }
  std::sort(found.begin(), found.end());
  std::vector<fs::path> files;
  for (auto& [iteration, file] : found) files.push_back(std::move(file));
  return files;
}

void prune_checkpoints(const fs::path& dir, int keep) {
  if (keep <= 0) return;
  const std::vector<fs::path> files = list_checkpoints(dir);
  if (files.size() <= static_cast<std::size_t>(keep)) return;
  for (std::size_t i = 0; i + static_cast<std::size_t>(keep) < files.size(); ++i) {
    std::error_code ec;
    fs::remove(files[i], ec);
    if (ec) {
      throw std::runtime_error(files[i].string() + ": cannot remove the older checkpoint (" +
                               ec.message() + "); --keep-checkpoints " + std::to_string(keep) +
                               " needs the folder writable");
    }
  }
}

}  // namespace gladius::cli
