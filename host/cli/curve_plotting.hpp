// Renders the learning curves of a `gladius reproduce` folder with matplotlib: writes the
// embedded plot script to DIR/plot_curves.py and runs it on DIR/curves.csv and DIR/results.csv.
#pragma once

#include <filesystem>
#include <string>

namespace gladius::cli {

struct PlotOutcome {
  bool rendered = false;
  std::string message;  // what was written, or why nothing was, and how to fix it
};

// Writes DIR/plot_curves.py, then runs it with the first Python that imports matplotlib:
// $GLADIUS_PYTHON when set, else python3 from PATH, then /usr/bin/python3. Its output goes to
// DIR/plot.log. Never throws for a missing Python or matplotlib: the outcome says so.
PlotOutcome render_curves(const std::filesystem::path& dir);

}  // namespace gladius::cli
