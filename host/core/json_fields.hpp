// Members of a JSON object read from a file header, each checked for presence, type and range
// before it is narrowed: nlohmann's get<int>() would cut 4294967303 to 7, get<std::size_t>()
// turn -1 into 2^64 - 1 and get<float>() 1e300 into infinity, all silently.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>

namespace gladius {

// Parses JSON text, refusing nesting deeper than `max_depth` before the parser descends
// further (copying, printing or comparing a 50 000-deep value recurses that deep). Throws
// nlohmann::json::parse_error on malformed text and std::invalid_argument when too deep.
inline nlohmann::json parse_json_within_depth(const std::string& text, int max_depth) {
  const nlohmann::json::parser_callback_t limit =
      [max_depth](int depth, nlohmann::json::parse_event_t event, nlohmann::json&) {
        using Event = nlohmann::json::parse_event_t;
        if (depth >= max_depth && (event == Event::object_start || event == Event::array_start)) {
          throw std::invalid_argument("nests arrays or objects more than " +
                                      std::to_string(max_depth) + " levels deep");
        }
        return true;
      };
  return nlohmann::json::parse(text, limit);
}

// The member `key` of `object`; throws std::invalid_argument "<key> is missing" otherwise.
inline const nlohmann::json& json_member(const nlohmann::json& object, const std::string& key) {
  if (!object.is_object()) throw std::invalid_argument("expected a JSON object holding " + key);
  const auto it = object.find(key);
  if (it == object.end()) throw std::invalid_argument(key + " is missing");
  return *it;
}

// An integer in [min, max]; a float, even 4.0, is refused (gladius writes integers as such).
template <class Int>
Int json_integer(const nlohmann::json& object, const std::string& key, Int min, Int max) {
  const nlohmann::json& value = json_member(object, key);
  const std::string range = "[" + std::to_string(min) + ", " + std::to_string(max) + "]";
  if (value.is_number_unsigned()) {
    const auto v = value.get<std::uint64_t>();
    if (!std::in_range<Int>(v) || std::cmp_less(v, min) || std::cmp_greater(v, max)) {
      throw std::invalid_argument(key + " is " + std::to_string(v) + ", outside " + range);
    }
    return static_cast<Int>(v);
  }
  if (value.is_number_integer()) {
    const auto v = value.get<std::int64_t>();
    if (!std::in_range<Int>(v) || std::cmp_less(v, min) || std::cmp_greater(v, max)) {
      throw std::invalid_argument(key + " is " + std::to_string(v) + ", outside " + range);
    }
    return static_cast<Int>(v);
  }
  throw std::invalid_argument(key + " must be an integer in " + range);
}

// A finite number that fits a float.
inline float json_float(const nlohmann::json& object, const std::string& key) {
  const nlohmann::json& value = json_member(object, key);
  if (!value.is_number()) throw std::invalid_argument(key + " must be a number");
  const auto v = value.get<double>();
  if (!std::isfinite(v) || std::fabs(v) > std::numeric_limits<float>::max()) {
    throw std::invalid_argument(key + " is " + value.dump() + ", not a finite float");
  }
  return static_cast<float>(v);
}

// A float as a JSON number that prints as the float's shortest round-trip decimal (0.99, not
// 0.9900000095367432, which is what the float widened to a double prints as): the double
// nearest that decimal, which json_float reads back as the same float. Where rounding that
// double to float would not give `v` back, or json_float would refuse it, `v` widened is kept,
// exact if long.
inline nlohmann::json float_json(float v) {
  if (!std::isfinite(v)) return static_cast<double>(v);
  char text[32];
  const auto printed = std::to_chars(text, text + sizeof text, v);
  double shortest = 0;
  const auto parsed = std::from_chars(text, printed.ptr, shortest);
  // Near FLT_MAX the shortest decimal can lie above it (3.4028235e+38), which json_float
  // refuses as out of range: those keep the exact widening too.
  if (printed.ec != std::errc() || parsed.ec != std::errc() || static_cast<float>(shortest) != v ||
      std::fabs(shortest) > std::numeric_limits<float>::max()) {
    return static_cast<double>(v);
  }
  return shortest;
}

// A member that later formats added: `out` keeps its default when `object` lacks `key`, and a
// present value must be true or false.
inline void optional_json_bool(const nlohmann::json& object, const std::string& key, bool& out) {
  if (!object.is_object() || !object.contains(key)) return;
  const nlohmann::json& value = object.at(key);
  if (!value.is_boolean()) throw std::invalid_argument(key + " must be true or false");
  out = value.get<bool>();
}

inline std::string json_string(const nlohmann::json& object, const std::string& key) {
  const nlohmann::json& value = json_member(object, key);
  if (!value.is_string()) throw std::invalid_argument(key + " must be a string");
  return value.get<std::string>();
}

}  // namespace gladius
