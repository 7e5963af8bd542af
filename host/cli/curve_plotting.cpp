#include "host/cli/curve_plotting.hpp"

#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <vector>

#include "host/cli/child_process.hpp"
#include "host/cli/plot_curves_script.hpp"
#include "host/cli/task_runner.hpp"
#include "host/core/atomic_file.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

// The Pythons to try. Debian's python3-matplotlib installs for the system interpreter, which a
// python3 earlier in PATH (a virtual environment, pyenv) hides, so that one is tried second.
std::vector<std::string> python_candidates() {
  if (const char* chosen = std::getenv("GLADIUS_PYTHON"); chosen != nullptr && *chosen) {
    return {chosen};
  }
  return {"python3", "/usr/bin/python3"};
}

// Whether `python` runs and imports matplotlib; `why` says what failed when not.
bool has_matplotlib(const std::string& python, const fs::path& log, std::string& why) {
  try {
    ChildProcess check(python, {"-c", "import matplotlib"}, log);
    const ExitStatus status = check.wait();
    if (status.success()) return true;
    why = python + ": cannot import matplotlib (" + last_line(log) + ")";
  } catch (const std::runtime_error&) {  // posix_spawnp found no such program
    why = python + ": not found";
  }
  return false;
}

}  // namespace

PlotOutcome render_curves(const fs::path& dir) {
  const fs::path script = dir / "plot_curves.py";
  const fs::path log = dir / "plot.log";
  write_file_atomically(script, kPlotCurvesScript);
  std::optional<std::string> python;
  std::string tried;
  for (const std::string& candidate : python_candidates()) {
    std::string why;
    if (has_matplotlib(candidate, log, why)) {
      python = candidate;
      break;
    }
    tried += (tried.empty() ? "" : "; ") + why;
  }
  const std::string replot = "gladius reproduce --plot-only " + dir.string();
  if (!python) {
    return {false, "no curves.png / curves.svg: no Python with matplotlib (" + tried +
                       "); install it with 'apt-get install python3-matplotlib' (or set "
                       "GLADIUS_PYTHON to a python that has it), then run '" +
                       replot + "'"};
  }
  ChildProcess plot(*python, {script.string(), dir.string()}, log);
  const ExitStatus status = plot.wait();
  if (!status.success()) {
    return {false, "no curves.png / curves.svg: " + script.string() + " failed (" +
                       status.describe() + ": " + last_line(log) + "); see " + log.string()};
  }
  for (const char* name : {"curves.png", "curves.svg"}) {
    if (!fs::exists(dir / name)) {
      return {false, script.string() + " ended without writing " + (dir / name).string() +
                         "; see " + log.string()};
    }
  }
  return {true, "wrote " + (dir / "curves.png").string() + " and " + (dir / "curves.svg").string() +
                    " (matplotlib, " + *python + ")"};
}

}  // namespace gladius::cli
