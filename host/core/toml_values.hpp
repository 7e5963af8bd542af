// The keys of a TOML table read with their types and ranges checked, for configs and sweep
// grids: every getter refuses a missing value's wrong type instead of skipping it, an integer
// outside the range its field can hold instead of narrowing it, and a non-finite number.
// Messages name the file and table ("<where>: key 'batch' ...").
#pragma once

#include <cpptoml.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace gladius {

class TomlTable {
 public:
  TomlTable(std::shared_ptr<cpptoml::table> table, std::string where)
      : table_(std::move(table)), where_(std::move(where)) {}

  const std::string& where() const { return where_; }
  const cpptoml::table& table() const { return *table_; }
  bool has(const std::string& key) const { return table_->contains(key); }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw std::invalid_argument(where_ + ": key '" + key + "' " + what);
  }

  // An integer in [min, max], refused (not clamped or cut) outside it.
  template <class Int>
  Int integer(const std::string& key, Int min, Int max) const {
    const auto v = table_->get_as<std::int64_t>(key);
    if (!v) fail(key, "must be an integer, found " + kind(key));
    if (std::cmp_less(*v, min) || std::cmp_greater(*v, max)) {
      fail(key, "= " + std::to_string(*v) + " is out of range: expected an integer in [" +
                    std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    return static_cast<Int>(*v);
  }

  // A finite number (an integer is accepted) that fits a float.
  float real(const std::string& key) const {
    const auto v = table_->get_as<double>(key);
    if (!v) fail(key, "must be a number, found " + kind(key));
    return checked_float(key, *v);
  }

  bool boolean(const std::string& key) const {
    const auto v = table_->get_as<bool>(key);
    if (!v) fail(key, "must be true or false");
    return *v;
  }

  std::string string(const std::string& key) const {
    const auto v = table_->get_as<std::string>(key);
    if (!v) fail(key, "must be a string, found " + kind(key));
    return *v;
  }

  // A number, or a list of numbers (at least one); each finite and fitting a float.
  std::vector<float> real_or_list(const std::string& key, const std::string& expected) const {
    std::vector<double> values;
    if (const auto one = table_->get_as<double>(key)) {
      values.push_back(*one);
    } else if (const auto list = table_->get_array_of<double>(key)) {
      values = *list;
      if (values.empty()) fail(key, "is an empty list; give at least one value");
    } else {
      fail(key, "must be " + expected + ", found " + kind(key));
    }
    std::vector<float> out;
    for (double v : values) out.push_back(checked_float(key, v));
    return out;
  }

  // A list of integers, each in [min, max] (an empty list is allowed).
  template <class Int>
  std::vector<Int> integer_list(const std::string& key, Int min, Int max,
                                const std::string& expected) const {
    const auto list = table_->get_array_of<std::int64_t>(key);
    if (!list) fail(key, "must be " + expected + ", found " + kind(key));
    std::vector<Int> out;
    for (std::int64_t v : *list) {
      if (std::cmp_less(v, min) || std::cmp_greater(v, max)) {
        fail(key, "holds " + std::to_string(v) + ", outside [" + std::to_string(min) + ", " +
                      std::to_string(max) + "]");
      }
      out.push_back(static_cast<Int>(v));
    }
    return out;
  }

  // What the key holds, for messages: "a string", "an array of 2 values", ...
  std::string kind(const std::string& key) const {
    if (!table_->contains(key)) return "nothing";
    const auto value = table_->get(key);
    if (value->is_table()) return "a table";
    if (value->is_table_array()) return "an array of tables";
    if (value->is_array()) {
      const auto n = value->as_array()->get().size();
      return n == 0 ? "an empty array" : "an array of " + std::to_string(n) + " values";
    }
    if (value->as<std::string>()) return "a string";
    if (value->as<bool>()) return "a boolean";
    if (value->as<std::int64_t>()) return "an integer";
    if (value->as<double>()) return "a number";
    return "a date or time";
  }

 private:
  float checked_float(const std::string& key, double v) const {
    if (!std::isfinite(v) || std::fabs(v) > std::numeric_limits<float>::max()) {
      std::ostringstream shown;
      shown << v;
      fail(key, "holds " + shown.str() + ", not a finite number a float can hold");
    }
    return static_cast<float>(v);
  }

  std::shared_ptr<cpptoml::table> table_;
  std::string where_;
};

}  // namespace gladius
