#include <algorithm>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <stdexcept>
#include <string>

#include "gladius/checkpoint.hpp"
#include "host/core/atomic_file.hpp"
#include "host/core/binary_file_format.hpp"
#include "host/core/config_json.hpp"

namespace gladius {
namespace {

constexpr char kMagic[8] = {'G', 'L', 'A', 'D', 'C', 'K', 'P', 'T'};

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw std::runtime_error(file.string() + ": " + what);
}

}  // namespace

void save_checkpoint(const std::filesystem::path& file, const Checkpoint& c) {
  const MlpLayout q(c.q_spec), xi(c.xi_spec);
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

Checkpoint load_checkpoint(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) fail(file, "cannot open the checkpoint (does it exist and is it readable?)");
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  constexpr std::size_t kFixed = sizeof(kMagic) + sizeof(std::uint32_t) + sizeof(std::uint64_t);
  if (data.size() < kFixed + sizeof(std::uint64_t) ||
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
  std::uint64_t stored = 0;
  std::memcpy(&stored, data.data() + data.size() - sizeof(stored), sizeof(stored));
  if (fnv1a64(data.data(), data.size() - sizeof(stored)) != stored) {
    fail(file, "checksum mismatch: the checkpoint is truncated or corrupted");
  }
  std::uint64_t header_size = 0;
  std::memcpy(&header_size, data.data() + sizeof(kMagic) + sizeof(version), sizeof(header_size));
  if (header_size > data.size() - kFixed - sizeof(stored)) fail(file, "header length is invalid");
  Checkpoint c;
  std::size_t q_stride = 0, xi_stride = 0, replicas = 0;
  try {
    const auto header = nlohmann::json::parse(data.substr(kFixed, header_size));
    c.q_spec = mlp_spec_from_json(header.at("q_spec"));
    c.xi_spec = mlp_spec_from_json(header.at("xi_spec"));
    c.config = config_from_json(header.at("config"));
    c.iteration = header.at("iteration").get<std::int64_t>();
    replicas = header.at("replicas").get<std::size_t>();
    q_stride = header.at("q_stride").get<std::size_t>();
    xi_stride = header.at("xi_stride").get<std::size_t>();
    c.algo = header.value("algo", std::string("off-gladius"));
    if (header.contains("algo_settings")) c.algo_settings = header.at("algo_settings").dump();
  } catch (const nlohmann::json::exception& e) {
    fail(file, std::string("header is malformed: ") + e.what());
  } catch (const std::invalid_argument& e) {
    fail(file, std::string("header holds an invalid network shape: ") + e.what());
  }
  if (MlpLayout(c.q_spec).stride() != q_stride || MlpLayout(c.xi_spec).stride() != xi_stride) {
    fail(file, "parameter layout in the header does not match its network shapes");
  }
  const std::size_t floats = replicas * 3 * (q_stride + xi_stride);
  if (data.size() != kFixed + header_size + floats * sizeof(float) + sizeof(stored)) {
    fail(file, "size does not match its header (" + std::to_string(replicas) + " replicas)");
  }
  const char* p = data.data() + kFixed + header_size;
  auto take = [&](std::size_t n) {
    std::vector<float> v(n);
    std::memcpy(v.data(), p, n * sizeof(float));
    p += n * sizeof(float);
    return v;
  };
  for (std::size_t r = 0; r < replicas; ++r) {
    ReplicaState s;
    s.q_params = take(q_stride);
    s.q_adam_m = take(q_stride);
    s.q_adam_v = take(q_stride);
    s.xi_params = take(xi_stride);
    s.xi_adam_m = take(xi_stride);
    s.xi_adam_v = take(xi_stride);
    c.replicas.push_back(std::move(s));
  }
  return c;
}

std::filesystem::path resolve_checkpoint(const std::filesystem::path& file_or_dir) {
  namespace fs = std::filesystem;
  if (!fs::exists(file_or_dir)) {
    throw std::runtime_error(file_or_dir.string() + ": no such checkpoint file or run folder");
  }
  if (!fs::is_directory(file_or_dir)) return file_or_dir;
  static const std::regex kName(R"(checkpoint-(\d+)\.gckpt)");
  fs::path best;
  long long best_iteration = -1;
  for (const auto& entry : fs::directory_iterator(file_or_dir)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file() && std::regex_match(name, m, kName)) {
      const long long it = std::stoll(m[1].str());
      if (it > best_iteration) {
        best_iteration = it;
        best = entry.path();
      }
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
