// The PPO policy file: versioned header, parameters, checksum (layout in gladius/ppo.hpp).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "gladius/ppo.hpp"
#include "host/core/atomic_file.hpp"
#include "host/core/binary_file_format.hpp"
#include "host/core/input_file.hpp"
#include "host/core/json_fields.hpp"

namespace gladius {
namespace {

constexpr char kMagic[8] = {'G', 'L', 'A', 'D', 'P', 'P', 'O', '\0'};

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw std::runtime_error(file.string() + ": " + what);
}

}  // namespace

void save_ppo_policy(const std::filesystem::path& file, const PpoPolicyFile& p) {
  const MlpLayout policy(p.policy_spec), value(p.value_spec);
  if (p.policy_params.size() != policy.stride() || p.value_params.size() != value.stride()) {
    throw std::invalid_argument("save_ppo_policy: parameter count does not match the networks");
  }
  const nlohmann::json header = {{"format", "gladius-ppo-policy"},
                                 {"env_id", p.env_id},
                                 {"activation", "relu"},
                                 {"policy_spec", mlp_spec_to_json(p.policy_spec)},
                                 {"value_spec", mlp_spec_to_json(p.value_spec)},
                                 {"policy_stride", policy.stride()},
                                 {"value_stride", value.stride()},
                                 {"steps", p.steps},
                                 {"episodes", p.episodes},
                                 {"recent_mean_return", p.recent_mean_return},
                                 {"target_return", p.target_return},
                                 {"reached_target", p.reached_target},
                                 {"seed", p.seed}};
  const std::string header_text = header.dump();
  std::string out(kMagic, sizeof(kMagic));
  append_bytes(out, kPpoPolicyVersion);
  append_bytes(out, static_cast<std::uint64_t>(header_text.size()));
  out += header_text;
  out.append(reinterpret_cast<const char*>(p.policy_params.data()),
             p.policy_params.size() * sizeof(float));
  out.append(reinterpret_cast<const char*>(p.value_params.data()),
             p.value_params.size() * sizeof(float));
  append_bytes(out, fnv1a64(out.data(), out.size()));
  write_file_atomically(file, out);
}

PpoPolicyFile load_ppo_policy(const std::filesystem::path& file) {
  const std::string data =
      read_input_file(file, "PPO policy", std::numeric_limits<std::uintmax_t>::max());
  constexpr std::size_t kFixed = sizeof(kMagic) + sizeof(std::uint32_t) + sizeof(std::uint64_t);
  std::uint64_t stored = 0;
  if (data.size() < kFixed + sizeof(stored) ||
      std::memcmp(data.data(), kMagic, sizeof(kMagic)) != 0) {
    fail(file, "not a gladius PPO policy (bad magic); pass a file written by 'gladius ppo'");
  }
  std::uint32_t version = 0;
  std::memcpy(&version, data.data() + sizeof(kMagic), sizeof(version));
  if (version != kPpoPolicyVersion) {
    fail(file, "PPO policy format version " + std::to_string(version) +
                   " is not supported (this gladius reads version " +
                   std::to_string(kPpoPolicyVersion) + ")");
  }
  std::memcpy(&stored, data.data() + data.size() - sizeof(stored), sizeof(stored));
  if (fnv1a64(data.data(), data.size() - sizeof(stored)) != stored) {
    fail(file, "checksum mismatch: the PPO policy is truncated or corrupted");
  }
  std::uint64_t header_size = 0;
  std::memcpy(&header_size, data.data() + sizeof(kMagic) + sizeof(version), sizeof(header_size));
  if (header_size > data.size() - kFixed - sizeof(stored)) fail(file, "header length is invalid");
  PpoPolicyFile p;
  std::size_t policy_stride = 0, value_stride = 0;
  try {
    constexpr int kMaxHeaderDepth = 16;  // the header nests three levels
    const auto h = parse_json_within_depth(data.substr(kFixed, header_size), kMaxHeaderDepth);
    p.env_id = json_string(h, "env_id");
    p.policy_spec = mlp_spec_from_json(json_member(h, "policy_spec"));
    p.value_spec = mlp_spec_from_json(json_member(h, "value_spec"));
    // Each at most the file's size, so the size check below cannot overflow.
    policy_stride = json_integer<std::size_t>(h, "policy_stride", 1, data.size());
    value_stride = json_integer<std::size_t>(h, "value_stride", 1, data.size());
    constexpr auto kMax = std::numeric_limits<std::int64_t>::max();
    p.steps = json_integer<std::int64_t>(h, "steps", 0, kMax);
    p.episodes = json_integer<std::int64_t>(h, "episodes", 0, kMax);
    p.recent_mean_return = h.at("recent_mean_return").is_number()
                               ? h.at("recent_mean_return").get<double>()
                               : std::nan("");
    p.target_return = h.at("target_return").get<double>();
    p.reached_target = h.at("reached_target").get<bool>();
    p.seed = h.at("seed").get<std::uint64_t>();
  } catch (const nlohmann::json::exception& e) {
    fail(file, std::string("header is malformed: ") + e.what());
  } catch (const std::invalid_argument& e) {
    fail(file, std::string("header names an invalid network: ") + e.what());
  }
  if (MlpLayout(p.policy_spec).stride() != policy_stride ||
      MlpLayout(p.value_spec).stride() != value_stride) {
    fail(file, "parameter layout in the header does not match its network shapes");
  }
  if (data.size() !=
      kFixed + header_size + (policy_stride + value_stride) * sizeof(float) + sizeof(stored)) {
    fail(file, "size does not match its header");
  }
  const char* floats = data.data() + kFixed + header_size;
  p.policy_params.resize(policy_stride);
  p.value_params.resize(value_stride);
  std::memcpy(p.policy_params.data(), floats, policy_stride * sizeof(float));
  std::memcpy(p.value_params.data(), floats + policy_stride * sizeof(float),
              value_stride * sizeof(float));
  for (const auto* params : {&p.policy_params, &p.value_params}) {
    for (float v : *params) {
      if (!std::isfinite(v)) fail(file, "holds non-finite weights; the policy is damaged");
    }
  }
  return p;
}

}  // namespace gladius
