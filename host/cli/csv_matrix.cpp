#include "host/cli/csv_matrix.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

#include "host/core/input_file.hpp"

namespace gladius::cli {
namespace {

// Observation files are a few MB at most; a larger one is not meant for `gladius q`.
constexpr std::uintmax_t kMaxCsvBytes = std::uintmax_t{1} << 30;

// A cell as a float: the whole cell (blanks around it aside) must be a decimal number that a
// float holds, read as a double first so that 1e39 is refused rather than cast.
bool parse_number(std::string_view cell, float& out) {
  const std::size_t begin = cell.find_first_not_of(" \t\r");
  const std::size_t end = cell.find_last_not_of(" \t\r");
  if (begin == std::string_view::npos) return false;
  const char* first = cell.data() + begin;
  const char* last = cell.data() + end + 1;
  if (*first == '+') ++first;
  double v = 0;
  const auto [stop, error] = std::from_chars(first, last, v);
  if (error != std::errc() || stop != last || first == last) return false;
  if (std::isfinite(v) && std::fabs(v) > std::numeric_limits<float>::max()) return false;
  out = static_cast<float>(v);
  return true;
}

CsvMatrix parse_csv_matrix(const std::filesystem::path& file, int expected_cols) {
  std::string text = read_input_file(file, "CSV file", kMaxCsvBytes);
  // Spreadsheet programs start UTF-8 CSV files with a byte-order mark; without stripping it
  // the first row's first cell is not a number and the row would be taken for a header.
  if (text.starts_with("\xEF\xBB\xBF")) text.erase(0, 3);
  std::istringstream in(text);
  CsvMatrix m;
  std::string line;
  int line_number = 0;
  bool first = true;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<std::string> cells;
    std::stringstream row(line);
    std::string cell;
    while (std::getline(row, cell, ',')) cells.push_back(cell);
    float value = 0;
    if (first && !parse_number(cells.front(), value)) {  // a header line
      first = false;
      continue;
    }
    first = false;
    const std::string where = file.string() + ":" + std::to_string(line_number);
    if (m.cols == 0) m.cols = static_cast<int>(cells.size());
    if (static_cast<int>(cells.size()) != m.cols) {
      throw std::runtime_error(where + ": row has " + std::to_string(cells.size()) +
                               " values but earlier rows have " + std::to_string(m.cols));
    }
    if (expected_cols > 0 && m.cols != expected_cols) {
      throw std::runtime_error(where + ": row has " + std::to_string(m.cols) +
                               " values but the network expects " + std::to_string(expected_cols) +
                               " per observation");
    }
    for (std::size_t c = 0; c < cells.size(); ++c) {
      if (!parse_number(cells[c], value) || !std::isfinite(value)) {
        throw std::runtime_error(where + " column " + std::to_string(c + 1) + ": '" + cells[c] +
                                 "' is not a finite number a float can hold");
      }
      m.values.push_back(value);
    }
    if (m.rows == std::numeric_limits<int>::max()) {
      throw std::runtime_error(where + ": more rows than gladius can evaluate at once");
    }
    ++m.rows;
  }
  if (m.rows == 0) throw std::runtime_error(file.string() + ": holds no rows of numbers");
  return m;
}

}  // namespace

CsvMatrix read_csv_matrix(const std::filesystem::path& file, int expected_cols) {
  try {
    return parse_csv_matrix(file, expected_cols);
  } catch (const std::bad_alloc&) {
    throw std::runtime_error(file.string() + ": does not fit in memory");
  }
}

}  // namespace gladius::cli
