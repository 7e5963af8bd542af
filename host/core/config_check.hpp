// The one way a config's validate() refuses a value: check(ok, field, value, expected) names the
// field, its value and what is expected.
#pragma once

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace gladius::config_checks {

template <class T>
std::string str(T value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

inline void check(bool ok, const std::string& field, const std::string& value,
                  const std::string& expected) {
  if (!ok) {
    throw std::invalid_argument(field + " = " + value + " is invalid: expected " + expected);
  }
}

inline bool positive_finite(float x) {
  return std::isfinite(x) && x > 0;
}

}  // namespace gladius::config_checks
