#include "host/cli/csv_matrix.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace gladius::cli {
namespace {

bool parse_number(const std::string& cell, float& out) {
  std::size_t begin = cell.find_first_not_of(" \t\r");
  std::size_t end = cell.find_last_not_of(" \t\r");
  if (begin == std::string::npos) return false;
  const std::string text = cell.substr(begin, end - begin + 1);
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used != text.size()) return false;
    out = static_cast<float>(v);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

CsvMatrix read_csv_matrix(const std::filesystem::path& file, int expected_cols) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot open (does it exist?)");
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
                                 "' is not a finite number");
      }
      m.values.push_back(value);
    }
    ++m.rows;
  }
  if (m.rows == 0) throw std::runtime_error(file.string() + ": holds no rows of numbers");
  return m;
}

}  // namespace gladius::cli
