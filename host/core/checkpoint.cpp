#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <regex>
#include <stdexcept>
#include <string>
#include <system_error>

#include "gladius/checkpoint.hpp"
#include "host/core/atomic_file.hpp"
#include "host/core/binary_file_format.hpp"
#include "host/core/config_json.hpp"
#include "host/core/input_file.hpp"
#include "host/core/json_fields.hpp"

namespace gladius {
namespace {

constexpr char kMagic[8] = {'G', 'L', 'A', 'D', 'C', 'K', 'P', 'T'};

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw std::runtime_error(file.string() + ": " + what);
}

}  // namespace

void save_checkpoint(const std::filesystem::path& file, const Checkpoint& c) {
  const MlpLayout q(c.q_spec), xi(c.xi_spec);
  // load_checkpoint refuses a file whose replica sections and settings disagree.
  if (c.replicas.size() != c.config.replicas.size()) {
    throw std::invalid_argument("save_checkpoint: " + std::to_string(c.replicas.size()) +
                                " replica states but settings for " +
                                std::to_string(c.config.replicas.size()));
  }
  nlohmann::json header = {{"format", "gladius-checkpoint"},
                           {"q_spec", mlp_spec_to_json(c.q_spec)},
                           {"xi_spec", mlp_spec_to_json(c.xi_spec)},
                           {"config", config_to_json(c.config)},
                           {"iteration", c.iteration},
                           {"replicas", c.replicas.size()},
                           {"q_stride", q.stride()},
                           {"xi_stride", xi.stride()}};
  if (c.algo != "off-gladius") {
    header["algo"] = c.algo;
    header["algo_settings"] =
        c.algo_settings.empty() ? nlohmann::json::object() : nlohmann::json::parse(c.algo_settings);
  }
  const std::string header_text = header.dump();
  std::string out(kMagic, sizeof(kMagic));
  append_bytes(out, kCheckpointVersion);
  append_bytes(out, static_cast<std::uint64_t>(header_text.size()));
  out += header_text;
  for (const ReplicaState& r : c.replicas) {
    const std::vector<float>* sections[] = {&r.q_params,  &r.q_adam_m,  &r.q_adam_v,
                                            &r.xi_params, &r.xi_adam_m, &r.xi_adam_v};
    for (int i = 0; i < 6; ++i) {
      const std::size_t expected = i < 3 ? q.stride() : xi.stride();
      if (sections[i]->size() != expected) {
        throw std::invalid_argument("save_checkpoint: replica section has the wrong size");
      }
      out.append(reinterpret_cast<const char*>(sections[i]->data()), expected * sizeof(float));
    }
  }
  append_bytes(out, fnv1a64(out.data(), out.size()));
  write_file_atomically(file, out);
}

namespace {

// A header is a few KB of JSON (specs, settings, one entry per replica); more is not ours.
constexpr std::uint64_t kMaxHeaderBytes = std::uint64_t{16} << 20;
// Headers nest four levels (config, replicas, one replica, a value).
constexpr int kMaxHeaderDepth = 16;
constexpr std::size_t kMaxReplicas = std::size_t{1} << 20;

// a * b, a + b, or a refusal naming what overflowed: every size computed from header values is
// checked before it is compared, so no wrapped product can pass a size check.
std::size_t checked_mul(std::size_t a, std::size_t b, const std::filesystem::path& file) {
  std::size_t out = 0;
  if (__builtin_mul_overflow(a, b, &out)) {
    fail(file, "header sizes overflow (" + std::to_string(a) + " x " + std::to_string(b) +
                   "); the checkpoint is damaged");
  }
  return out;
}
std::size_t checked_add(std::size_t a, std::size_t b, const std::filesystem::path& file) {
  std::size_t out = 0;
  if (__builtin_add_overflow(a, b, &out)) {
    fail(file, "header sizes overflow; the checkpoint is damaged");
  }
  return out;
}

// The floats of one section, checked: finite, and for an Adam second moment non-negative
// (v is a running mean of squared gradients); anything else would train or evaluate to NaN.
std::vector<float> read_section(const char*& p, std::size_t count, const std::string& what,
                                bool second_moment, const std::filesystem::path& file) {
  std::vector<float> values(count);
  std::memcpy(values.data(), p, count * sizeof(float));
  p += count * sizeof(float);
  for (std::size_t i = 0; i < count; ++i) {
    if (!std::isfinite(values[i]) || (second_moment && values[i] < 0)) {
      fail(file, what + " value " + std::to_string(i) + " is " + std::to_string(values[i]) +
                     (second_moment ? "; an Adam second moment must be finite and non-negative"
                                    : "; weights must be finite (did the run diverge?)"));
    }
  }
  return values;
}

Checkpoint read_checkpoint(const std::filesystem::path& file) {
  const std::string data =
      read_input_file(file, "checkpoint", std::numeric_limits<std::uintmax_t>::max());
  constexpr std::size_t kFixed = sizeof(kMagic) + sizeof(std::uint32_t) + sizeof(std::uint64_t);
  std::uint64_t stored = 0;
  if (data.size() < kFixed + sizeof(stored) ||
      std::memcmp(data.data(), kMagic, sizeof(kMagic)) != 0) {
    fail(file, "not a gladius checkpoint (bad magic); pass a file written by 'gladius train'");
  }
  std::uint32_t version = 0;
  std::memcpy(&version, data.data() + sizeof(kMagic), sizeof(version));
  if (version != kCheckpointVersion) {
    fail(file, "checkpoint format version " + std::to_string(version) +
                   " is not supported (this gladius reads version " +
                   std::to_string(kCheckpointVersion) + ")");
  }
  std::memcpy(&stored, data.data() + data.size() - sizeof(stored), sizeof(stored));
  if (fnv1a64(data.data(), data.size() - sizeof(stored)) != stored) {
    fail(file, "checksum mismatch: the checkpoint is truncated or corrupted");
  }
  std::uint64_t header_size = 0;
  std::memcpy(&header_size, data.data() + sizeof(kMagic) + sizeof(version), sizeof(header_size));
  if (header_size > data.size() - kFixed - sizeof(stored) || header_size > kMaxHeaderBytes) {
    fail(file, "header length " + std::to_string(header_size) + " is invalid (the file has " +
                   std::to_string(data.size()) + " bytes)");
  }
  Checkpoint c;
  std::size_t q_stride = 0, xi_stride = 0, replicas = 0;
  try {
    const nlohmann::json header =
        parse_json_within_depth(data.substr(kFixed, header_size), kMaxHeaderDepth);
    if (!header.is_object()) throw std::invalid_argument("is not a JSON object");
    if (header.contains("format") && header["format"] != "gladius-checkpoint") {
      throw std::invalid_argument("format is " + header["format"].dump() +
                                  ", expected \"gladius-checkpoint\"");
    }
    c.q_spec = mlp_spec_from_json(json_member(header, "q_spec"));
    c.xi_spec = mlp_spec_from_json(json_member(header, "xi_spec"));
    c.config = config_from_json(json_member(header, "config"));
    c.config.validate();
    c.iteration = json_integer<std::int64_t>(header, "iteration", 0,
                                             std::numeric_limits<std::int64_t>::max());
    replicas = json_integer<std::size_t>(header, "replicas", 1, kMaxReplicas);
    q_stride = json_integer<std::size_t>(header, "q_stride", 1, data.size());
    xi_stride = json_integer<std::size_t>(header, "xi_stride", 1, data.size());
    if (header.contains("algo")) c.algo = json_string(header, "algo");
    if (c.algo != "off-gladius" && c.algo != "cql" && c.algo != "optidice") {
      throw std::invalid_argument("algo is '" + c.algo +
                                  "', expected off-gladius, cql or optidice");
    }
    if (header.contains("algo_settings")) {
      if (!header["algo_settings"].is_object()) {
        throw std::invalid_argument("algo_settings must be a JSON object");
      }
      c.algo_settings = header["algo_settings"].dump();
    }
  } catch (const nlohmann::json::exception& e) {
    fail(file, std::string("header is malformed: ") + e.what());
  } catch (const std::invalid_argument& e) {
    fail(file, std::string("header is invalid: ") + e.what());
  }
  if (c.config.replicas.size() != replicas) {
    fail(file, "header holds " + std::to_string(replicas) + " replica sections but settings for " +
                   std::to_string(c.config.replicas.size()) +
                   " replicas; the checkpoint is damaged");
  }
  if (c.q_spec.input_dim != c.xi_spec.input_dim) {
    fail(file, "its networks read different observation sizes (" +
                   std::to_string(c.q_spec.input_dim) + " and " +
                   std::to_string(c.xi_spec.input_dim) + "); the checkpoint is damaged");
  }
  if (MlpLayout(c.q_spec).stride() != q_stride || MlpLayout(c.xi_spec).stride() != xi_stride) {
    fail(file, "parameter layout in the header does not match its network shapes");
  }
  const std::size_t per_replica = checked_mul(3, checked_add(q_stride, xi_stride, file), file);
  const std::size_t floats = checked_mul(replicas, per_replica, file);
  const std::size_t expected = checked_add(checked_add(kFixed + sizeof(stored), header_size, file),
                                           checked_mul(floats, sizeof(float), file), file);
  if (data.size() != expected) {
    fail(file, "size " + std::to_string(data.size()) + " bytes does not match its header (" +
                   std::to_string(replicas) + " replicas of " + std::to_string(per_replica) +
                   " floats need " + std::to_string(expected) + " bytes)");
  }
  const char* p = data.data() + kFixed + header_size;
  for (std::size_t r = 0; r < replicas; ++r) {
    const std::string name = "replica " + std::to_string(r) + " ";
    ReplicaState s;
    s.q_params = read_section(p, q_stride, name + "q params", false, file);
    s.q_adam_m = read_section(p, q_stride, name + "q Adam m", false, file);
    s.q_adam_v = read_section(p, q_stride, name + "q Adam v", true, file);
    s.xi_params = read_section(p, xi_stride, name + "xi params", false, file);
    s.xi_adam_m = read_section(p, xi_stride, name + "xi Adam m", false, file);
    s.xi_adam_v = read_section(p, xi_stride, name + "xi Adam v", true, file);
    c.replicas.push_back(std::move(s));
  }
  return c;
}

}  // namespace

Checkpoint load_checkpoint(const std::filesystem::path& file) {
  try {
    return read_checkpoint(file);
  } catch (const std::bad_alloc&) {
    // Every size was checked against the file's before allocating: this checkpoint really is
    // larger than the memory left.
    throw std::runtime_error(file.string() + ": the checkpoint does not fit in memory");
  } catch (const std::length_error&) {
    throw std::runtime_error(file.string() + ": the checkpoint does not fit in memory");
  }
}

std::filesystem::path resolve_checkpoint(const std::filesystem::path& file_or_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(file_or_dir, ec);
  if (!fs::exists(status)) {
    throw std::runtime_error(file_or_dir.string() + ": no such checkpoint file or run folder");
  }
  if (!fs::is_directory(status)) return file_or_dir;
  static const std::regex kName(R"(checkpoint-(\d+)\.gckpt)");
  fs::path best;
  std::uint64_t best_iteration = 0;
  fs::directory_iterator entries(file_or_dir, ec);
  if (ec) {
    throw std::runtime_error(file_or_dir.string() + ": the run folder cannot be listed (" +
                             ec.message() + ")");
  }
  for (const auto& entry : entries) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (!std::regex_match(name, m, kName) || !entry.is_regular_file(ec)) continue;
    const std::string digits = m[1].str();
    std::uint64_t it = 0;
    const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), it);
    if (error != std::errc() || end != digits.data() + digits.size()) {
      throw std::runtime_error(entry.path().string() +
                               ": its iteration number does not fit 64 bits; rename or remove it");
    }
    if (best.empty() || it > best_iteration) {
      best_iteration = it;
      best = entry.path();
    }
  }
  if (best.empty()) {
    throw std::runtime_error(file_or_dir.string() +
                             ": run folder holds no checkpoint-<iteration>.gckpt file");
  }
  return best;
}

Checkpoint make_checkpoint(const OffGladiusTrainer& trainer) {
  Checkpoint c;
  c.q_spec = trainer.q_layout().spec();
  c.xi_spec = trainer.xi_layout().spec();
  c.config = trainer.config();
  c.iteration = trainer.iteration();
  for (int r = 0; r < trainer.replicas(); ++r) c.replicas.push_back(trainer.state(r));
  return c;
}

}  // namespace gladius
