// Minari's metadata text: JSON as Python's json module writes it, and Gymnasium spaces and
// EnvSpecs serialised the way minari.serialization does.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace gladius::data_detail {

// Parses JSON written by Python, which spells non-finite floats as the bare tokens NaN,
// Infinity and -Infinity (outside strings). nlohmann rejects those, so they are rewritten to the
// strings "NaN", "Infinity", "-Infinity" first; json_number() reads them back as doubles.
// Throws std::runtime_error "<origin>: ..." on malformed text and on nesting deeper than
// kMaxJsonDepth (Minari's metadata nests three levels; printing or copying a 50 000-deep value
// would recurse that deep).
nlohmann::json parse_python_json(const std::string& text, const std::string& origin);
inline constexpr int kMaxJsonDepth = 64;

// A JSON value as text for an error message, cut to a readable length.
std::string json_excerpt(const nlohmann::json& value);

// A JSON number, or one of the strings parse_python_json() leaves for non-finite values.
// Throws std::runtime_error "<origin>: ..." otherwise.
double json_number(const nlohmann::json& value, const std::string& origin);

// How Python's repr() / json.dumps writes a double (shortest round trip, "4.0", "1e-05",
// "Infinity"), so gladius-written metadata reads exactly like minari-written metadata.
std::string python_float_repr(double value);

// `value` as Python's json.dumps writes it with its default separators (", " and ": ", no
// indent, non-ASCII escaped) and python_float_repr() floats: Minari writes metadata.json so.
std::string python_json_dumps(const nlohmann::ordered_json& value);

// The parts of gymnasium.spaces.Box that gladius uses: a 1-D float Box.
struct BoxSpace {
  int dim = 0;
  std::string dtype;  // "float32" or "float64"
  std::vector<double> low, high;
};

// `serialized` is the space string minari stores (itself JSON). `origin` prefixes errors, e.g.
// "data/metadata.json: observation_space".
BoxSpace parse_box_space(const std::string& serialized, const std::string& origin);
// Returns n of a Discrete space; rejects start != 0 and other space types.
int parse_discrete_space(const std::string& serialized, const std::string& origin);

// Serialised like minari.serialization.serialize_space (key order and spacing included).
// Empty low/high mean unbounded (-Infinity / Infinity per dimension). Gymnasium keeps a float32
// Box's bounds as float32, which Minari writes as the doubles they are (4.8 as
// 4.800000190734863): the caller passes them so.
std::string serialize_box_space(int dim, const std::vector<double>& low,
                                const std::vector<double>& high);
std::string serialize_discrete_space(int n);

// The env id inside a metadata env_spec value: null, an EnvSpec JSON string (Minari's form), or
// a bare id. Returns "" for null.
std::string env_id_from_env_spec(const nlohmann::json& env_spec, const std::string& origin);
// An EnvSpec JSON string as gymnasium's EnvSpec.to_json writes it, so minari can load the
// dataset and recover the environment. The Gymnasium registrations of the environments gladius
// ports are filled in; other ids get a spec with no entry point.
std::string env_spec_json(const std::string& env_id);

}  // namespace gladius::data_detail
