// Numeric command-line options, read exactly. CLI11 2.1 converts integers with strtoll and
// strtoull without an overflow check (99999999999999999999 becomes INT64_MAX, -1 an unsigned
// 2^64 - 1, 0x10 sixteen) and floats through long double (1e39 does not fit a float, and the
// conversion is then undefined). exact_number<T>() checks the text before CLI11 converts it
// and refuses, naming the option, anything but a decimal number that T holds as written.
#pragma once

#include <CLI/CLI.hpp>

#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <system_error>
#include <type_traits>

namespace gladius::cli {

// "" when `text` is a decimal number of type T, otherwise what is wrong with it.
template <class T>
std::string number_problem(const std::string& text) {
  const char* first = text.data();
  const char* last = text.data() + text.size();
  if (first != last && *first == '+') ++first;  // "+5" is 5, as strtol reads it
  if constexpr (std::is_integral_v<T>) {
    const std::string range = "[" + std::to_string(std::numeric_limits<T>::min()) + ", " +
                              std::to_string(std::numeric_limits<T>::max()) + "]";
    if constexpr (std::is_unsigned_v<T>) {
      if (first != last && *first == '-') {
        return "'" + text + "' is negative: expected a non-negative integer in " + range;
      }
    }
    T value{};
    const auto [end, error] = std::from_chars(first, last, value);
    if (error == std::errc::result_out_of_range) {
      return "'" + text + "' is out of range: expected an integer in " + range;
    }
    if (error != std::errc() || end != last || first == last) {
      return "'" + text + "' is not a decimal integer (expected one in " + range + ")";
    }
  } else {
    double value = 0;
    const auto [end, error] = std::from_chars(first, last, value);
    if (error == std::errc::result_out_of_range ||
        (error == std::errc() && end == last && std::isfinite(value) &&
         std::fabs(value) > static_cast<double>(std::numeric_limits<T>::max()))) {
      return "'" + text + "' is out of range for a " +
             (sizeof(T) == sizeof(float) ? std::string("float") : std::string("double"));
    }
    if (error != std::errc() || end != last || first == last) {
      return "'" + text + "' is not a number";
    }
    if (!std::isfinite(value)) return "'" + text + "' is not a finite number";
  }
  return "";
}

template <class T>
CLI::Validator exact_number() {
  // No description: the help keeps CLI11's own type name (INT, UINT, FLOAT).
  return CLI::Validator([](std::string& text) { return number_problem<T>(text); }, "",
                        "exact_number");
}

namespace number_options_detail {
template <class T>
struct Value {
  using type = T;
};
template <class T>
struct Value<std::optional<T>> {
  using type = T;
};
}  // namespace number_options_detail

// cmd->add_option(name, value, description) with exact_number attached for the option's type
// (the value type of a std::optional).
template <class T>
CLI::Option* add_number_option(CLI::App* cmd, const std::string& name, T& value,
                               const std::string& description) {
  using Number = typename number_options_detail::Value<T>::type;
  static_assert(std::is_arithmetic_v<Number> && !std::is_same_v<Number, bool>);
  return cmd->add_option(name, value, description)->check(exact_number<Number>());
}

}  // namespace gladius::cli
