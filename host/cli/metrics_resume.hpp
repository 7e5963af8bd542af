// The metrics file of a resumed run (DESIGN.md section 13): the rows an interrupted run wrote
// after its last checkpoint are dropped, so that the resumed run appends the same rows an
// uninterrupted run would have written, once each, under one header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace gladius::cli {

struct MetricsResumePoint {
  std::size_t rows_kept = 0;
  std::size_t rows_dropped = 0;  // rows after the checkpoint, and a cut last line
  double elapsed_s = 0;          // the largest elapsed_s of the rows kept
};

// Rewrites `file` (atomically) with its header and the rows of iterations up to `iteration`.
// A CSV file (jsonl false) must start with exactly `csv_header`, the header this build writes;
// a JSONL file holds one object with an integer "iteration" per line. A line without its newline
// (a write cut off) is dropped. Throws std::runtime_error naming the file and the line otherwise.
MetricsResumePoint truncate_metrics_after(const std::filesystem::path& file, bool jsonl,
                                          const std::string& csv_header, std::int64_t iteration);

}  // namespace gladius::cli
