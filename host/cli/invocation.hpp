// What started this process, for the records a command writes beside its outputs (run.json,
// collection.json; DESIGN.md section 7): the arguments and the time it started.
#pragma once

#include <string>
#include <vector>

namespace gladius::cli {

// Called by main() before the arguments are parsed, and by each gladius.train call from Python
// (with the flags its keywords became).
void record_invocation(int argc, const char* const* argv);

// The command line as given, argv[0] included (empty before record_invocation).
const std::vector<std::string>& invocation_arguments();

// When record_invocation ran, in ISO 8601 UTC to the second: "2025-03-01T12:34:56Z".
const std::string& invocation_started_at();

}  // namespace gladius::cli
