#include "host/cli/cli_parsing.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace gladius::cli {
namespace {

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ',')) parts.push_back(part);
  return parts;
}

}  // namespace

std::vector<int> parse_hidden(const std::string& text, const std::string& flag) {
  if (text.empty() || text == "none") return {};
  std::vector<int> widths;
  for (const std::string& part : split(text)) {
    std::size_t used = 0;
    int width = 0;
    try {
      width = std::stoi(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != part.size() || width <= 0) {
      throw std::invalid_argument(flag + " '" + text +
                                  "' is invalid: expected positive widths separated by commas "
                                  "(e.g. 128,128) or 'none' for a linear model");
    }
    widths.push_back(width);
  }
  return widths;
}

namespace {

std::vector<float> parse_number_list(const std::string& text, const std::string& flag,
                                     bool allow_zero) {
  std::vector<float> values;
  for (const std::string& part : split(text)) {
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != part.size() || !std::isfinite(value) || value < 0 ||
        (value == 0 && !allow_zero)) {
      throw std::invalid_argument(flag + " '" + text + "' is invalid: expected " +
                                  (allow_zero ? "non-negative" : "positive") +
                                  " numbers separated by commas");
    }
    values.push_back(static_cast<float>(value));
  }
  if (values.empty()) throw std::invalid_argument(flag + " needs at least one value");
  return values;
}

}  // namespace

std::vector<float> parse_positive_list(const std::string& text, const std::string& flag) {
  return parse_number_list(text, flag, false);
}

std::vector<float> parse_nonnegative_list(const std::string& text, const std::string& flag) {
  return parse_number_list(text, flag, true);
}

}  // namespace gladius::cli
