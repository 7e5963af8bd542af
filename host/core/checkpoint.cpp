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
#include "host/core/algorithm_registry.hpp"
#include "host/core/atomic_file.hpp"
#include "host/core/binary_file_format.hpp"
#include "host/core/input_file.hpp"
#include "host/core/json_fields.hpp"

namespace gladius {
namespace {

constexpr char kMagic[8] = {'G', 'L', 'A', 'D', 'C', 'K', 'P', 'T'};

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw std::runtime_error(file.string() + ": " + what);
}

// A network's name becomes part of header keys ("<name>_spec") and of messages.
bool valid_network_name(const std::string& name) {
  return !name.empty() && name.size() <= 32 && std::all_of(name.begin(), name.end(), [](char ch) {
    return (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_';
  });
}

}  // namespace

void save_checkpoint(const std::filesystem::path& file, const Checkpoint& c) {
  const TrainerState& st = c.state;
  const std::size_t R = static_cast<std::size_t>(std::max(st.replicas, 0));
  auto refuse = [](const std::string& what) {
    throw std::invalid_argument("save_checkpoint: " + what);
  };
  // load_checkpoint refuses a file whose replica sections and settings disagree.
  if (R != c.common().replicas.size()) {
    refuse(std::to_string(st.replicas) + " replica states but settings for " +
           std::to_string(c.common().replicas.size()));
  }
  if (st.networks.empty()) refuse("the state holds no network");
  const AlgoConfigJson settings = algo_config_to_json(c.config);
  nlohmann::json header = {{"format", "gladius-checkpoint"},
                           {"algo", std::string(algo_name(c.algo()))},
                           {"config", settings.config},
                           {"iteration", st.iteration},
                           {"replicas", R},
                           {"networks", nlohmann::json::array()},
                           {"metric_slots", kNumMetrics}};
  if (!settings.settings.empty()) header["algo_settings"] = settings.settings;
  for (const NetworkState& n : st.networks) {
    if (!valid_network_name(n.name) || header.contains(n.name + "_spec")) {
      refuse("network name '" + n.name + "' is empty, repeated or not [a-z0-9_]");
    }
    const std::size_t total = n.stride() * R;
    if (n.params.size() != total ||
        (n.optimized && (n.adam_m.size() != total || n.adam_v.size() != total))) {
      refuse("network " + n.name + " has the wrong size for " + std::to_string(R) + " replicas");
    }
    header["networks"].push_back(n.name);
    header[n.name + "_spec"] = mlp_spec_to_json(n.spec);
    header[n.name + "_stride"] = n.stride();
    if (n.optimized) header[n.name + "_adam_step"] = n.adam_step;
  }
  if (!st.metric_sums.empty() && st.metric_sums.size() != R * kNumMetrics) {
    refuse("the metric sums have the wrong size for " + std::to_string(R) + " replicas");
  }
  const std::string header_text = header.dump();
  std::string out(kMagic, sizeof(kMagic));
  append_bytes(out, kCheckpointVersion);
  append_bytes(out, static_cast<std::uint64_t>(header_text.size()));
  out += header_text;
  auto append_floats = [&out](const float* data, std::size_t count) {
    out.append(reinterpret_cast<const char*>(data), count * sizeof(float));
  };
  const std::vector<float> no_metrics(kNumMetrics, 0.0f);
  for (std::size_t r = 0; r < R; ++r) {
    for (const NetworkState& n : st.networks) {
      const std::size_t stride = n.stride(), o = r * stride;
      append_floats(n.params.data() + o, stride);
      if (n.optimized) {
        append_floats(n.adam_m.data() + o, stride);
        append_floats(n.adam_v.data() + o, stride);
      }
    }
    append_floats(
        st.metric_sums.empty() ? no_metrics.data() : st.metric_sums.data() + r * kNumMetrics,
        kNumMetrics);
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

// What a section holds, for its check and its message.
enum class Section { kWeights, kSecondMoment, kMetricSums };

// The floats of one section, checked: finite, and for an Adam second moment non-negative
// (v is a running mean of squared gradients); anything else would train or evaluate to NaN.
void read_section(const char*& p, std::size_t count, const std::string& what, Section kind,
                  const std::filesystem::path& file, float* values) {
  std::memcpy(values, p, count * sizeof(float));
  p += count * sizeof(float);
  const bool second_moment = kind == Section::kSecondMoment;
  for (std::size_t i = 0; i < count; ++i) {
    if (!std::isfinite(values[i]) || (second_moment && values[i] < 0)) {
      fail(file,
           what + " value " + std::to_string(i) + " is " + std::to_string(values[i]) +
               (second_moment ? "; an Adam second moment must be finite and non-negative"
                : kind == Section::kWeights ? "; weights must be finite (did the run diverge?)"
                                            : "; metric sums must be finite"));
    }
  }
}

// iteration x xi_steps, the xi Adam steps of a version 1 Off-GLADIUS file.
std::int64_t checked_iterations(std::int64_t iteration, int xi_steps) {
  std::int64_t out = 0;
  if (__builtin_mul_overflow(iteration, static_cast<std::int64_t>(xi_steps), &out)) {
    throw std::invalid_argument("iteration x xi_steps overflows; the checkpoint is damaged");
  }
  return out;
}

// One network as the file stores it: its sections per replica are params, and Adam m and v
// when `stored_moments` (version 1 stores them for every network, zeros for CQL's target).
struct StoredNetwork {
  NetworkState state;
  std::size_t stride = 0;
  bool stored_moments = true;
};

// The networks of a version 1 file: two, in the q and xi slots, whose meaning and Adam step
// counts follow from the algorithm (each network's Adam advanced once per iteration, Off-GLADIUS's
// xi xi_steps times).
std::vector<StoredNetwork> version1_networks(const nlohmann::json& header, const Checkpoint& c,
                                             std::size_t file_size, std::string& not_resumable) {
  StoredNetwork q, xi;
  q.state.spec = mlp_spec_from_json(json_member(header, "q_spec"));
  xi.state.spec = mlp_spec_from_json(json_member(header, "xi_spec"));
  q.stride = json_integer<std::size_t>(header, "q_stride", 1, file_size);
  xi.stride = json_integer<std::size_t>(header, "xi_stride", 1, file_size);
  q.state.adam_step = c.state.iteration;
  xi.state.adam_step = c.state.iteration;
  switch (c.algo()) {
    case Algo::kOffGladius:
      q.state.name = "q";
      xi.state.name = "xi";
      xi.state.adam_step =
          checked_iterations(c.state.iteration, std::get<OffGladiusConfig>(c.config).xi_steps);
      break;
    case Algo::kCql:
      q.state.name = "q";
      xi.state.name = "target";
      xi.state.optimized = false;
      break;
    case Algo::kOptiDice:
      q.state.name = "policy";
      xi.state.name = "nu";
      not_resumable =
          "checkpoint format version 1 did not store OptiDICE's w network: this checkpoint "
          "evaluates but cannot resume training (checkpoints of version " +
          std::to_string(kCheckpointVersion) + " do)";
      break;
  }
  return {q, xi};
}

// The networks a version 2 header lists.
std::vector<StoredNetwork> version2_networks(const nlohmann::json& header, std::size_t file_size) {
  const nlohmann::json& names = json_member(header, "networks");
  constexpr std::size_t kMaxNetworks = 16;
  if (!names.is_array() || names.empty() || names.size() > kMaxNetworks) {
    throw std::invalid_argument("networks must be a list of 1 to " + std::to_string(kMaxNetworks) +
                                " network names");
  }
  std::vector<StoredNetwork> out;
  for (const nlohmann::json& entry : names) {
    StoredNetwork n;
    if (!entry.is_string() || !valid_network_name(entry.get<std::string>())) {
      throw std::invalid_argument("networks holds " + entry.dump() +
                                  ", not a network name of [a-z0-9_]");
    }
    n.state.name = entry.get<std::string>();
    for (const StoredNetwork& other : out) {
      if (other.state.name == n.state.name) {
        throw std::invalid_argument("networks lists '" + n.state.name + "' twice");
      }
    }
    n.state.spec = mlp_spec_from_json(json_member(header, n.state.name + "_spec"));
    n.stride = json_integer<std::size_t>(header, n.state.name + "_stride", 1, file_size);
    const std::string step = n.state.name + "_adam_step";
    n.state.optimized = header.contains(step);
    n.stored_moments = n.state.optimized;
    if (n.state.optimized) {
      n.state.adam_step =
          json_integer<std::int64_t>(header, step, 0, std::numeric_limits<std::int64_t>::max());
    }
    out.push_back(std::move(n));
  }
  return out;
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
  if (version < kOldestCheckpointVersion || version > kCheckpointVersion) {
    fail(file, "checkpoint format version " + std::to_string(version) +
                   " is not supported (this gladius reads versions " +
                   std::to_string(kOldestCheckpointVersion) + " to " +
                   std::to_string(kCheckpointVersion) + " and writes version " +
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
  c.format_version = version;
  std::vector<StoredNetwork> networks;
  std::size_t replicas = 0, metric_slots = 0;
  try {
    const nlohmann::json header =
        parse_json_within_depth(data.substr(kFixed, header_size), kMaxHeaderDepth);
    if (!header.is_object()) throw std::invalid_argument("is not a JSON object");
    if (header.contains("format") && header["format"] != "gladius-checkpoint") {
      throw std::invalid_argument("format is " + header["format"].dump() +
                                  ", expected \"gladius-checkpoint\"");
    }
    // A header without "algo" was written by Off-GLADIUS before the baselines existed.
    Algo algo = Algo::kOffGladius;
    if (header.contains("algo")) {
      const std::string name = json_string(header, "algo");
      const auto& algos = all_algos();
      const auto known =
          std::find_if(algos.begin(), algos.end(), [&](Algo a) { return algo_name(a) == name; });
      if (known == algos.end()) {
        throw std::invalid_argument("algo is '" + name + "', expected " + algo_choices());
      }
      algo = *known;
    }
    const nlohmann::json* settings = nullptr;
    if (header.contains("algo_settings")) {
      if (!header["algo_settings"].is_object()) {
        throw std::invalid_argument("algo_settings must be a JSON object");
      }
      settings = &header["algo_settings"];
    }
    c.config = algo_config_from_json(algo, json_member(header, "config"), settings);
    validate(c.config);
    c.state.iteration = json_integer<std::int64_t>(header, "iteration", 0,
                                                   std::numeric_limits<std::int64_t>::max());
    replicas = json_integer<std::size_t>(header, "replicas", 1, kMaxReplicas);
    c.state.replicas = static_cast<int>(replicas);
    if (version == 1) {
      networks = version1_networks(header, c, data.size(), c.not_resumable);
    } else {
      networks = version2_networks(header, data.size());
      metric_slots = json_integer<std::size_t>(header, "metric_slots", kNumMetrics, kNumMetrics);
    }
  } catch (const nlohmann::json::exception& e) {
    fail(file, std::string("header is malformed: ") + e.what());
  } catch (const std::invalid_argument& e) {
    fail(file, std::string("header is invalid: ") + e.what());
  }
  if (c.common().replicas.size() != replicas) {
    fail(file, "header holds " + std::to_string(replicas) + " replica sections but settings for " +
                   std::to_string(c.common().replicas.size()) +
                   " replicas; the checkpoint is damaged");
  }
  for (const StoredNetwork& n : networks) {
    const int first = networks.front().state.spec.input_dim;
    if (n.state.spec.input_dim != first) {
      fail(file, "its networks read different observation sizes (" + std::to_string(first) +
                     " and " + std::to_string(n.state.spec.input_dim) +
                     "); the checkpoint is damaged");
    }
  }
  std::size_t per_replica = metric_slots;
  for (const StoredNetwork& n : networks) {
    if (MlpLayout(n.state.spec).stride() != n.stride) {
      fail(file, "parameter layout in the header does not match its network shapes");
    }
    per_replica =
        checked_add(per_replica, checked_mul(n.stored_moments ? 3 : 1, n.stride, file), file);
  }
  const std::size_t floats = checked_mul(replicas, per_replica, file);
  const std::size_t expected = checked_add(checked_add(kFixed + sizeof(stored), header_size, file),
                                           checked_mul(floats, sizeof(float), file), file);
  if (data.size() != expected) {
    fail(file, "size " + std::to_string(data.size()) + " bytes does not match its header (" +
                   std::to_string(replicas) + " replicas of " + std::to_string(per_replica) +
                   " floats need " + std::to_string(expected) + " bytes)");
  }
  for (StoredNetwork& n : networks) {
    n.state.params.resize(replicas * n.stride);
    if (n.state.optimized) {
      n.state.adam_m.resize(replicas * n.stride);
      n.state.adam_v.resize(replicas * n.stride);
    }
  }
  if (metric_slots > 0) c.state.metric_sums.resize(replicas * kNumMetrics);
  const char* p = data.data() + kFixed + header_size;
  for (std::size_t r = 0; r < replicas; ++r) {
    const std::string replica = "replica " + std::to_string(r) + " ";
    for (StoredNetwork& n : networks) {
      const std::string name = replica + n.state.name;
      const std::size_t o = r * n.stride;
      read_section(p, n.stride, name + " params", Section::kWeights, file,
                   n.state.params.data() + o);
      if (!n.stored_moments) continue;
      if (n.state.optimized) {
        read_section(p, n.stride, name + " Adam m", Section::kWeights, file,
                     n.state.adam_m.data() + o);
        read_section(p, n.stride, name + " Adam v", Section::kSecondMoment, file,
                     n.state.adam_v.data() + o);
      } else {  // version 1's zero moments of a network Adam does not train
        std::vector<float> unused(n.stride);
        read_section(p, n.stride, name + " Adam m", Section::kWeights, file, unused.data());
        read_section(p, n.stride, name + " Adam v", Section::kSecondMoment, file, unused.data());
      }
    }
    if (metric_slots > 0) {
      read_section(p, metric_slots, replica + "metric sums", Section::kMetricSums, file,
                   c.state.metric_sums.data() + r * kNumMetrics);
    }
  }
  for (StoredNetwork& n : networks) c.state.networks.push_back(std::move(n.state));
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

Checkpoint make_checkpoint(const Trainer& trainer) {
  Checkpoint c;
  c.config = trainer.algo_config();
  c.state = trainer.save_state();
  return c;
}

void restore_checkpoint(Trainer& trainer, const Checkpoint& checkpoint) {
  if (checkpoint.algo() != trainer.algo()) {
    throw std::invalid_argument(
        "the checkpoint holds a " + std::string(algo_name(checkpoint.algo())) +
        " run; it cannot resume a " + std::string(algo_name(trainer.algo())) + " trainer");
  }
  if (!checkpoint.not_resumable.empty()) throw std::invalid_argument(checkpoint.not_resumable);
  trainer.restore_state(checkpoint.state);
}

std::unique_ptr<Trainer> resume_trainer(Backend& backend, const Dataset& data,
                                        const Checkpoint& checkpoint) {
  if (!checkpoint.not_resumable.empty()) throw std::invalid_argument(checkpoint.not_resumable);
  std::unique_ptr<Trainer> trainer = make_trainer(backend, data, checkpoint.config);
  restore_checkpoint(*trainer, checkpoint);
  return trainer;
}

}  // namespace gladius
