// Pieces shared by gladius's binary files (checkpoints, PPO policies): the FNV-1a 64 checksum,
// little-endian appends, and the JSON form of an MlpSpec in their headers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gladius/mlp.hpp"

namespace gladius {

inline std::uint64_t fnv1a64(const char* data, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 0x100000001b3ull;
  }
  return h;
}

// Appends the bytes of a trivially copyable value.
template <class T>
void append_bytes(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

inline nlohmann::json mlp_spec_to_json(const MlpSpec& s) {
  return {{"input_dim", s.input_dim}, {"hidden", s.hidden}, {"output_dim", s.output_dim}};
}

// Throws nlohmann::json::exception on missing keys, std::invalid_argument on a bad shape.
inline MlpSpec mlp_spec_from_json(const nlohmann::json& j) {
  MlpSpec s;
  s.input_dim = j.at("input_dim").get<int>();
  s.hidden = j.at("hidden").get<std::vector<int>>();
  s.output_dim = j.at("output_dim").get<int>();
  s.validate();
  return s;
}

}  // namespace gladius
