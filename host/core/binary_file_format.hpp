// Pieces shared by gladius's binary files (checkpoints, PPO policies): the FNV-1a 64 checksum,
// little-endian appends, and the JSON form of an MlpSpec in their headers.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gladius/mlp.hpp"
#include "host/core/json_fields.hpp"

namespace gladius {

inline std::uint64_t fnv1a64(const char* data, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 0x100000001b3ull;
  }
  return h;
}

// More hidden layers than any gladius network has (the kernels' activation cache is sized by
// the sum of widths); a header claiming more is damaged.
inline constexpr std::size_t kMaxHiddenLayers = 64;

// Appends the bytes of a trivially copyable value.
template <class T>
void append_bytes(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

// layer_norm is written only when set, so the headers of plain networks are those written
// before the option existed.
inline nlohmann::json mlp_spec_to_json(const MlpSpec& s) {
  nlohmann::json j = {
      {"input_dim", s.input_dim}, {"hidden", s.hidden}, {"output_dim", s.output_dim}};
  if (s.layer_norm) j["layer_norm"] = true;
  return j;
}

// Throws std::invalid_argument naming the key on a missing, mistyped or out-of-range value
// and on a shape MlpSpec::validate refuses.
inline MlpSpec mlp_spec_from_json(const nlohmann::json& j) {
  constexpr int kMaxDim = std::numeric_limits<int>::max();
  MlpSpec s;
  s.input_dim = json_integer<int>(j, "input_dim", 1, kMaxDim);
  const nlohmann::json& hidden = json_member(j, "hidden");
  if (!hidden.is_array() || hidden.size() > kMaxHiddenLayers) {
    throw std::invalid_argument("hidden must be a list of at most " +
                                std::to_string(kMaxHiddenLayers) + " layer widths");
  }
  for (std::size_t i = 0; i < hidden.size(); ++i) {
    const std::string key = "hidden[" + std::to_string(i) + "]";
    s.hidden.push_back(
        json_integer<int>(nlohmann::json{{key, hidden[i]}}, key, 1, MlpSpec::kMaxWidth));
  }
  s.output_dim = json_integer<int>(j, "output_dim", 1, kMaxDim);
  optional_json_bool(j, "layer_norm", s.layer_norm);
  s.validate();
  return s;
}

}  // namespace gladius
