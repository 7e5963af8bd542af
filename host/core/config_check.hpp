// The one way a config's validate() refuses a value: the field, the value and what is expected.
#pragma once

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace gladius {

template <class T>
std::string config_value_text(T value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

inline void check_config(bool ok, const std::string& field, const std::string& value,
                         const std::string& expected) {
  if (!ok) {
    throw std::invalid_argument(field + " = " + value + " is invalid: expected " + expected);
  }
}

inline bool positive_finite(float x) {
  return std::isfinite(x) && x > 0;
}

}  // namespace gladius
