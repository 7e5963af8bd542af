// The options of a `gladius train` run that --resume needs back, as run.json records them under
// "run" (DESIGN.md section 13). The resolved training config is recorded beside them, under
// "config" and, for a baseline, "algo_settings" (the registry's JSON, DESIGN.md section 2.3).
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace gladius::cli {

struct RunOptions {
  std::string algo;     // run.json "algo"
  std::string dataset;  // absolute, so a resume from another folder finds it
  std::string backend;  // the --backend choice ("cpu", "cuda"), not the backend's description
  std::string metrics_format;
  std::string env;  // "" without evaluation
  std::int64_t eval_every = 0;
  int eval_episodes = 0;
  std::string eval_policy;
  std::uint64_t eval_seed = 0;
  std::int64_t checkpoint_every = 0;
  double checkpoint_minutes = 0;
  int keep_checkpoints = 0;
};

// The "run" member of run.json.
nlohmann::json run_options_json(const RunOptions& options);

struct RecordedRun {
  nlohmann::json record;  // all of run.json
  RunOptions options;
};

// Reads DIR/run.json for --resume DIR. Throws std::runtime_error naming the file and the member
// that is missing or wrong, or an algorithm the registry does not know.
RecordedRun read_run_record(const std::filesystem::path& dir);

}  // namespace gladius::cli
