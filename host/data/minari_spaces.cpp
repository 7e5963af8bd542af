#include "host/data/minari_spaces.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "host/core/json_fields.hpp"

namespace gladius::data_detail {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& origin, const std::string& what) {
  throw std::runtime_error(origin + ": " + what);
}

json parse_space_object(const std::string& serialized, const std::string& origin) {
  json space = parse_python_json(serialized, origin);
  if (!space.is_object() || !space.contains("type") || !space["type"].is_string()) {
    fail(origin, "is not a serialised Gymnasium space (expected a JSON object with a \"type\")");
  }
  return space;
}

std::int64_t json_integer(const json& value, const std::string& origin) {
  if (value.is_number_integer()) return value.get<std::int64_t>();
  // Python writes numpy ints as ints, but a hand-written file may say 4.0.
  if (value.is_number_float()) {
    const double d = value.get<double>();
    if (std::isfinite(d) && d == std::floor(d) && std::fabs(d) < 9e15) {
      return static_cast<std::int64_t>(d);
    }
  }
  fail(origin, "expected an integer, found " + json_excerpt(value));
}

std::vector<double> box_bound(const json& space, const char* key, int dim, double unbounded,
                              const std::string& origin) {
  const std::string where = origin + " " + key;
  if (!space.contains(key) || space[key].is_null()) {
    return std::vector<double>(static_cast<std::size_t>(dim), unbounded);
  }
  const json& bound = space[key];
  if (!bound.is_array()) {
    return std::vector<double>(static_cast<std::size_t>(dim), json_number(bound, where));
  }
  if (bound.size() != static_cast<std::size_t>(dim)) {
    fail(where, "has " + std::to_string(bound.size()) + " entries but the shape is [" +
                    std::to_string(dim) + "]");
  }
  std::vector<double> out;
  out.reserve(bound.size());
  for (const json& v : bound) out.push_back(json_number(v, where));
  return out;
}

// Why an observation space that is not a Box cannot be read, and how to make it one: gladius
// trains on float vectors, which gymnasium.spaces.flatten gives for every space (one-hot for
// discrete parts).
std::string not_a_box_message(const json& space, const std::string& type) {
  const std::string rewrite =
      " and write the dataset again with observation_space = "
      "gymnasium.spaces.flatten_space(space)";
  if (type == "Discrete") {
    std::string n = "n";
    if (space.contains("n") && space["n"].is_number_integer()) n = space["n"].dump();
    return "is a Discrete(" + n +
           ") space; gladius trains on float vectors: one-hot the observations (observation k "
           "becomes a float32 vector of length " +
           n + " with 1 at index k - start, as gymnasium.spaces.flatten(space, obs) gives)" +
           rewrite + " (a Box(0, 1, (" + n + ",), float32))";
  }
  if (type == "Dict" || type == "Tuple") {
    return "is a " + type +
           " space; gladius trains on one flat float vector per step: flatten every "
           "observation with gymnasium.spaces.flatten(space, obs) (Box parts concatenated, "
           "Discrete parts one-hot)" +
           rewrite;
  }
  if (type == "MultiDiscrete" || type == "MultiBinary") {
    return "is a " + type +
           " space; gladius trains on float vectors: flatten every observation with "
           "gymnasium.spaces.flatten(space, obs) (one-hot per component)" +
           rewrite;
  }
  return "is a " + type + " space; gladius reads observations from a 1-D Box space";
}

std::string json_string_literal(const std::string& s) {
  return json(s).dump();
}

}  // namespace

json parse_python_json(const std::string& text, const std::string& origin) {
  std::string rewritten;
  rewritten.reserve(text.size() + 16);
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      rewritten += c;
      if (c == '\\' && i + 1 < text.size()) {
        rewritten += text[++i];
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    const std::string_view rest(text.data() + i, text.size() - i);
    if (c == '"') {
      in_string = true;
      rewritten += c;
    } else if (rest.starts_with("NaN")) {
      rewritten += "\"NaN\"";
      i += 2;
    } else if (rest.starts_with("-Infinity")) {
      rewritten += "\"-Infinity\"";
      i += 8;
    } else if (rest.starts_with("Infinity")) {
      rewritten += "\"Infinity\"";
      i += 7;
    } else {
      rewritten += c;
    }
  }
  try {
    return parse_json_within_depth(rewritten, kMaxJsonDepth);
  } catch (const json::parse_error& e) {
    fail(origin, std::string("is not valid JSON (") + e.what() + ")");
  } catch (const std::invalid_argument& e) {
    fail(origin, std::string(e.what()) + "; Minari's metadata is never that deep");
  }
}

std::string json_excerpt(const json& value) {
  constexpr std::size_t kShown = 80;
  std::string text = value.dump();
  if (text.size() > kShown) text = text.substr(0, kShown) + "...";
  return text;
}

double json_number(const json& value, const std::string& origin) {
  if (value.is_number()) return value.get<double>();
  if (value.is_string()) {
    const auto& s = value.get_ref<const std::string&>();
    if (s == "NaN") return std::numeric_limits<double>::quiet_NaN();
    if (s == "Infinity") return std::numeric_limits<double>::infinity();
    if (s == "-Infinity") return -std::numeric_limits<double>::infinity();
  }
  fail(origin, "expected a number, found " + json_excerpt(value));
}

std::string python_float_repr(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "Infinity" : "-Infinity";
  char buf[64];
  const auto result = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::scientific);
  std::string s(buf, result.ptr);  // shortest round trip, e.g. "-4.800000190734863e+00"
  const bool negative = s.front() == '-';
  if (negative) s.erase(0, 1);
  const std::size_t e = s.find('e');
  const int exponent = std::atoi(s.c_str() + e + 1);
  std::string digits;
  for (std::size_t i = 0; i < e; ++i) {
    if (s[i] != '.') digits += s[i];
  }
  // Python's repr switches to exponent notation outside 1e-4 <= |x| < 1e16.
  std::string out;
  if (exponent >= -4 && exponent < 16) {
    const int point = exponent + 1;  // digits before the decimal point
    const auto n = static_cast<int>(digits.size());
    if (point <= 0) {
      out = "0." + std::string(static_cast<std::size_t>(-point), '0') + digits;
    } else if (point >= n) {
      out = digits + std::string(static_cast<std::size_t>(point - n), '0') + ".0";
    } else {
      out = digits.substr(0, static_cast<std::size_t>(point)) + "." +
            digits.substr(static_cast<std::size_t>(point));
    }
  } else {
    out = digits.substr(0, 1);
    if (digits.size() > 1) out += "." + digits.substr(1);
    std::string exp_digits = std::to_string(std::abs(exponent));
    if (exp_digits.size() < 2) exp_digits.insert(0, "0");
    out += std::string(exponent < 0 ? "e-" : "e+") + exp_digits;
  }
  return negative ? "-" + out : out;
}

std::string python_json_dumps(const nlohmann::ordered_json& value) {
  switch (value.type()) {
    case nlohmann::ordered_json::value_t::object: {
      std::string out = "{";
      bool first = true;
      for (const auto& [key, member] : value.items()) {
        if (!first) out += ", ";
        first = false;
        out += nlohmann::ordered_json(key).dump(-1, ' ', true) + ": " + python_json_dumps(member);
      }
      return out + "}";
    }
    case nlohmann::ordered_json::value_t::array: {
      std::string out = "[";
      for (std::size_t i = 0; i < value.size(); ++i) {
        if (i > 0) out += ", ";
        out += python_json_dumps(value[i]);
      }
      return out + "]";
    }
    case nlohmann::ordered_json::value_t::number_float:
      return python_float_repr(value.get<double>());
    default:
      // Strings (ensure_ascii, as Python), integers, booleans and null print alike.
      return value.dump(-1, ' ', true);
  }
}

BoxSpace parse_box_space(const std::string& serialized, const std::string& origin) {
  const json space = parse_space_object(serialized, origin);
  const std::string type = space["type"].get<std::string>();
  if (type != "Box") fail(origin, not_a_box_message(space, type));
  if (!space.contains("shape") || !space["shape"].is_array()) {
    fail(origin, "Box has no \"shape\" list");
  }
  const json& shape = space["shape"];
  if (shape.size() != 1) {
    fail(origin, "Box shape " + json_excerpt(shape) +
                     " is not 1-D; gladius needs flat vector observations (shape [obs_dim]): "
                     "reshape every observation to one row (numpy's obs.reshape(-1)) and write "
                     "the dataset again with a Box of shape (obs_dim,)");
  }
  const std::int64_t dim = json_integer(shape[0], origin + " shape");
  if (dim <= 0 || dim > std::numeric_limits<int>::max()) {
    fail(origin, "Box shape [" + std::to_string(dim) + "] must have a positive dimension");
  }
  BoxSpace box;
  box.dim = static_cast<int>(dim);
  box.dtype = "float32";
  if (space.contains("dtype")) {
    if (!space["dtype"].is_string()) fail(origin, "Box \"dtype\" is not a string");
    box.dtype = space["dtype"].get<std::string>();
  }
  if (box.dtype != "float32" && box.dtype != "float64") {
    fail(origin, "Box dtype is " + box.dtype + "; gladius reads float32 or float64 observations");
  }
  box.low = box_bound(space, "low", box.dim, -std::numeric_limits<double>::infinity(), origin);
  box.high = box_bound(space, "high", box.dim, std::numeric_limits<double>::infinity(), origin);
  return box;
}

int parse_discrete_space(const std::string& serialized, const std::string& origin) {
  const json space = parse_space_object(serialized, origin);
  const std::string type = space["type"].get<std::string>();
  if (type != "Discrete") {
    fail(origin, "is a " + type +
                     " space; gladius trains on finite actions and needs a Discrete action space");
  }
  if (!space.contains("n")) fail(origin, "Discrete space has no \"n\"");
  const std::int64_t n = json_integer(space["n"], origin + " n");
  if (n <= 0 || n > std::numeric_limits<int>::max()) {
    fail(origin, "Discrete(" + std::to_string(n) + ") must have a positive number of actions");
  }
  const std::int64_t start = space.contains("start") ? json_integer(space["start"], origin) : 0;
  if (start != 0) {
    fail(origin, "is Discrete(" + std::to_string(n) + ", start=" + std::to_string(start) +
                     "); gladius needs actions numbered from 0: subtract " + std::to_string(start) +
                     " from every action and write start=0");
  }
  return static_cast<int>(n);
}

std::string serialize_box_space(int dim, const std::vector<double>& low,
                                const std::vector<double>& high) {
  auto bound = [dim](const std::vector<double>& values, double unbounded) {
    std::string out = "[";
    for (int i = 0; i < dim; ++i) {
      if (i > 0) out += ", ";
      out += python_float_repr(values.empty() ? unbounded : values[static_cast<std::size_t>(i)]);
    }
    return out + "]";
  };
  const double inf = std::numeric_limits<double>::infinity();
  return "{\"type\": \"Box\", \"dtype\": \"float32\", \"shape\": [" + std::to_string(dim) +
         "], \"low\": " + bound(low, -inf) + ", \"high\": " + bound(high, inf) + "}";
}

std::string serialize_discrete_space(int n) {
  return "{\"type\": \"Discrete\", \"dtype\": \"int64\", \"start\": 0, \"n\": " +
         std::to_string(n) + "}";
}

std::string env_id_from_env_spec(const json& env_spec, const std::string& origin) {
  if (env_spec.is_null()) return "";
  if (env_spec.is_object()) {
    if (env_spec.contains("id") && env_spec["id"].is_string()) return env_spec["id"];
    fail(origin, "env_spec has no \"id\" string");
  }
  if (!env_spec.is_string()) fail(origin, "env_spec is neither null nor a string");
  const std::string& text = env_spec.get_ref<const std::string&>();
  json parsed;
  try {
    parsed = parse_python_json(text, origin);
  } catch (const std::runtime_error&) {
    return text;  // a bare id such as "CartPole-v1"
  }
  if (parsed.is_object() && parsed.contains("id") && parsed["id"].is_string()) {
    return parsed["id"];
  }
  if (parsed.is_string()) return parsed;
  fail(origin, "env_spec is JSON without an \"id\" string");
}

std::string env_spec_json(const std::string& env_id) {
  struct Registration {
    const char* id;
    const char* entry_point;
    const char* reward_threshold;
    int max_episode_steps;
    const char* vector_entry_point;
  };
  // Gymnasium 1.x registrations (gymnasium/envs/__init__.py) of the environments gladius ports.
  static const Registration known[] = {
      {"CartPole-v1", "\"gymnasium.envs.classic_control.cartpole:CartPoleEnv\"", "475.0", 500,
       "\"gymnasium.envs.classic_control.cartpole:CartPoleVectorEnv\""},
      {"Acrobot-v1", "\"gymnasium.envs.classic_control.acrobot:AcrobotEnv\"", "-100.0", 500,
       "null"},
      {"LunarLander-v3", "\"gymnasium.envs.box2d.lunar_lander:LunarLander\"", "200", 1000, "null"},
  };
  std::string entry_point = "null", reward_threshold = "null", max_steps = "null",
              vector_entry_point = "null";
  for (const Registration& r : known) {
    if (env_id == r.id) {
      entry_point = r.entry_point;
      reward_threshold = r.reward_threshold;
      max_steps = std::to_string(r.max_episode_steps);
      vector_entry_point = r.vector_entry_point;
    }
  }
  return "{\"id\": " + json_string_literal(env_id) + ", \"entry_point\": " + entry_point +
         ", \"reward_threshold\": " + reward_threshold +
         ", \"nondeterministic\": false, \"max_episode_steps\": " + max_steps +
         ", \"order_enforce\": true, \"disable_env_checker\": false, \"kwargs\": {}, "
         "\"additional_wrappers\": [], \"vector_entry_point\": " +
         vector_entry_point + "}";
}

}  // namespace gladius::data_detail
