#include "host/cli/cli_parsing.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "gladius/mlp.hpp"

namespace gladius::cli {
namespace {

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  std::string part;
  while (std::getline(in, part, ',')) parts.push_back(part);
  return parts;
}

// The whole of `part` as a T (from_chars: decimal only, out-of-range refused, not clamped).
template <class T>
bool parse_exactly(const std::string& part, T& out) {
  const char* first = part.data();
  const char* last = part.data() + part.size();
  if (first != last && *first == '+') ++first;
  const auto [end, error] = std::from_chars(first, last, out);
  return error == std::errc() && end == last && first != last;
}

}  // namespace

std::vector<int> parse_hidden(const std::string& text, const std::string& flag) {
  if (text.empty() || text == "none") return {};
  std::vector<int> widths;
  for (const std::string& part : split(text)) {
    int width = 0;
    if (!parse_exactly(part, width) || width <= 0 || width > MlpSpec::kMaxWidth) {
      throw std::invalid_argument(flag + " '" + text + "' is invalid: expected widths from 1 to " +
                                  std::to_string(MlpSpec::kMaxWidth) +
                                  " separated by commas (e.g. 128,128) or 'none' for a linear "
                                  "model");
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
    double value = 0;
    if (!parse_exactly(part, value) || !std::isfinite(value) || value < 0 ||
        (value == 0 && !allow_zero) || value > std::numeric_limits<float>::max()) {
      throw std::invalid_argument(flag + " '" + text + "' is invalid: expected " +
                                  (allow_zero ? "non-negative" : "positive") +
                                  " numbers separated by commas (each finite and within a "
                                  "float's range)");
    }
    values.push_back(static_cast<float>(value));
  }
  if (values.empty()) throw std::invalid_argument(flag + " needs at least one value");
  return values;
}

}  // namespace

std::vector<int> parse_replica_selection(const std::string& text, const std::string& flag,
                                         int replicas, const std::string& holder) {
  std::vector<int> selected;
  if (text == "all") {
    for (int r = 0; r < replicas; ++r) selected.push_back(r);
    return selected;
  }
  for (const std::string& part : split(text)) {
    int r = -1;
    if (!parse_exactly(part, r) || r < 0 || r >= replicas) {
      throw std::invalid_argument(flag + ": '" + part + "' is not a replica of " + holder +
                                  ", which holds replicas 0.." + std::to_string(replicas - 1) +
                                  "; pass replica numbers separated by commas, or all");
    }
    if (std::find(selected.begin(), selected.end(), r) != selected.end()) {
      throw std::invalid_argument(flag + " names replica " + std::to_string(r) + " twice");
    }
    selected.push_back(r);
  }
  if (selected.empty()) throw std::invalid_argument(flag + " needs at least one replica");
  return selected;
}

std::vector<float> parse_positive_list(const std::string& text, const std::string& flag) {
  return parse_number_list(text, flag, false);
}

std::vector<float> parse_nonnegative_list(const std::string& text, const std::string& flag) {
  return parse_number_list(text, flag, true);
}

std::vector<std::optional<float>> parse_number_or_auto_list(const std::string& text,
                                                            const std::string& flag) {
  std::vector<std::optional<float>> values;
  for (const std::string& part : split(text)) {
    if (part == "auto") {
      values.emplace_back(std::nullopt);
      continue;
    }
    double value = 0;
    if (!parse_exactly(part, value) || !std::isfinite(value) ||
        std::abs(value) > std::numeric_limits<float>::max()) {
      throw std::invalid_argument(flag + " '" + text +
                                  "' is invalid: expected numbers (each finite and within a "
                                  "float's range) or auto, separated by commas");
    }
    values.push_back(static_cast<float>(value));
  }
  if (values.empty()) throw std::invalid_argument(flag + " needs at least one value");
  return values;
}

}  // namespace gladius::cli
