#include "host/cli/run_record.hpp"

#include <limits>
#include <stdexcept>

#include "gladius/trainer.hpp"
#include "host/core/input_file.hpp"
#include "host/core/json_fields.hpp"

namespace gladius::cli {

namespace fs = std::filesystem;

nlohmann::json run_options_json(const RunOptions& o) {
  return {{"dataset", o.dataset},
          {"backend", o.backend},
          {"metrics_format", o.metrics_format},
          {"env", o.env},
          {"eval_every", o.eval_every},
          {"eval_episodes", o.eval_episodes},
          {"eval_policy", o.eval_policy},
          {"eval_seed", o.eval_seed},
          {"checkpoint_every", o.checkpoint_every},
          {"checkpoint_minutes", o.checkpoint_minutes},
          {"keep_checkpoints", o.keep_checkpoints}};
}

RecordedRun read_run_record(const fs::path& dir) {
  const fs::path file = dir / "run.json";
  constexpr std::uintmax_t kMaxBytes = std::uintmax_t{1} << 26;
  RecordedRun run;
  try {
    run.record = parse_json_within_depth(read_input_file(file, "run record", kMaxBytes), 64);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(file.string() + ": not a run record (" + e.what() + ")");
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
  RunOptions& o = run.options;
  constexpr auto kInt64 = std::numeric_limits<std::int64_t>::max();
  constexpr auto kInt = std::numeric_limits<int>::max();
  try {
    o.algo = json_string(run.record, "algo");
    const nlohmann::json& r = json_member(run.record, "run");
    o.dataset = json_string(r, "dataset");
    o.backend = json_string(r, "backend");
    o.metrics_format = json_string(r, "metrics_format");
    o.env = json_string(r, "env");
    o.eval_every = json_integer<std::int64_t>(r, "eval_every", 1, kInt64);
    o.eval_episodes = json_integer<int>(r, "eval_episodes", 1, kInt);
    o.eval_policy = json_string(r, "eval_policy");
    o.eval_seed =
        json_integer<std::uint64_t>(r, "eval_seed", 0, std::numeric_limits<std::uint64_t>::max());
    o.checkpoint_every = json_integer<std::int64_t>(r, "checkpoint_every", 1, kInt64);
    const nlohmann::json& minutes = json_member(r, "checkpoint_minutes");
    if (!minutes.is_number() || !(minutes.get<double>() > 0)) {
      throw std::invalid_argument("checkpoint_minutes must be a positive number");
    }
    o.checkpoint_minutes = minutes.get<double>();
    o.keep_checkpoints = json_integer<int>(r, "keep_checkpoints", 0, kInt);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(file.string() + ": " + e.what() +
                             "; the run record was not written by this version of gladius "
                             "train, so the run cannot be resumed");
  }
  // Every algorithm resumes: its checkpoint holds all of its training state (DESIGN.md
  // section 7).
  try {
    parse_algo(o.algo);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
  return run;
}

}  // namespace gladius::cli
