// A numeric CSV file as a row-major matrix: observations for `gladius q`, references to compare.
#pragma once

#include <filesystem>
#include <vector>

namespace gladius::cli {

struct CsvMatrix {
  int rows = 0;
  int cols = 0;
  std::vector<float> values;  // rows x cols
};

// Reads comma-separated finite numbers, one row per line. A UTF-8 byte-order mark is skipped. A
// first line that does not start with a number is a header and is skipped; blank lines are
// skipped. Throws std::runtime_error naming file, line and column on a non-number, a value a
// float cannot hold or a ragged row, when `expected_cols` > 0 and differs, and naming the file
// when it is not a regular, readable file.
CsvMatrix read_csv_matrix(const std::filesystem::path& file, int expected_cols = 0);

}  // namespace gladius::cli
