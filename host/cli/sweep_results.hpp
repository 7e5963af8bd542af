// The results table of a sweep (DIR/results.csv, or one shard's DIR/results-shard-i-of-N.csv):
// one row per run, and the merge of a complete set of shard tables.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "host/core/sweep_grid.hpp"

namespace gladius::cli {

struct SweepResult {
  SweepRun run;
  std::string env;  // the dataset's environment ("none": not evaluated)
  std::int64_t iterations = 0;
  std::optional<double> final_eval_return, best_eval_return;
  double final_descent_loss = 0;
  std::string curve;  // relative to the sweep folder: curves/<id>.csv
};

// The table's text: a header, then one row per result in the given order. Numbers are written
// in their shortest exact form, so equal runs give equal bytes.
std::string format_results_table(const std::vector<SweepResult>& results);

// Shortest text that reads back as the same double, so equal numbers give equal bytes.
std::string format_exact(double value);

// "results.csv", or "results-shard-i-of-N.csv" for a shard.
std::string results_file_name(std::optional<std::pair<std::size_t, std::size_t>> shard);

// Concatenates DIR/results-shard-*-of-N.csv into DIR/results.csv (atomically), sorted by id.
// Refuses, naming the files, when shards of different N are mixed, a shard is missing, a header
// differs, or an id is missing or appears twice. Returns the number of rows.
std::size_t merge_shard_tables(const std::filesystem::path& dir);

}  // namespace gladius::cli
