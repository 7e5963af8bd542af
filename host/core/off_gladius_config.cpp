#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "gladius/mlp.hpp"
#include "gladius/off_gladius_config.hpp"
#include "host/core/config_check.hpp"
#include "host/core/toml_file.hpp"
#include "host/core/toml_values.hpp"

namespace gladius {
namespace {

using config_checks::check;
using config_checks::str;

}  // namespace

void OffGladiusConfig::validate() const {
  TrainerConfig::validate();
  check(xi_steps >= 1 && xi_steps <= kMaxXiSteps, "xi_steps", str(xi_steps),
        "at least 1 ascent step per iteration, at most " + str(kMaxXiSteps));
  // The iteration samples xi_steps + 1 batches as one block of rows, indexed with int.
  const std::int64_t rows = (static_cast<std::int64_t>(xi_steps) + 1) * batch;
  check(rows <= kMaxRowsPerIteration, "(xi_steps + 1) x batch", str(rows),
        "at most " + str(kMaxRowsPerIteration) + " rows sampled per iteration");
  check(std::isfinite(schedule_c2) && schedule_c2 >= 0, "schedule_c2", str(schedule_c2),
        "a non-negative offset");
  check(average_window >= 1 && average_window <= kMaxIterations, "average_window",
        str(average_window), "a positive window of at most " + str(kMaxIterations) + " iterations");
  check(mc_warm_start >= 0 && mc_warm_start <= kMaxIterations, "mc_warm_start", str(mc_warm_start),
        "0 (off) or a number of iterations of at most " + str(kMaxIterations));
  for (std::size_t i = 0; i < replicas.size(); ++i) {
    const ReplicaConfig& r = replicas[i];
    const std::string prefix = replicas.size() == 1 ? "" : "replica[" + str(i) + "].";
    check(r.lr_decay == 0 || schedule == StepSchedule::kConstant, prefix + "lr_decay",
          str(r.lr_decay), "0 with schedule = \"inverse_time\", which sets the decay itself");
  }
}

OffGladiusConfig OffGladiusConfig::paper_defaults(const std::string& env_id) {
  OffGladiusConfig c;
  ReplicaConfig& r = c.replicas.front();
  if (env_id == "CartPole-v1") {
    c.iterations = 20000;
    c.xi_steps = 5;
    r.lr_q = 3e-4f;
    r.lr_xi = 3e-3f;
    r.lambda = 1.0f;
  } else if (env_id == "Acrobot-v1") {
    c.iterations = 30000;
    c.xi_steps = 5;
    r.lr_q = 3e-4f;
    r.lr_xi = 3e-4f;
    r.lambda = 0.1f;
  } else if (env_id == "LunarLander-v3") {
    c.iterations = 50000;
    c.xi_steps = 10;
    r.lr_q = 3e-4f;
    r.lr_xi = 3e-3f;
    r.lambda = 0.1f;
  } else {
    throw std::invalid_argument("no paper defaults for environment '" + env_id +
                                "': expected CartPole-v1, Acrobot-v1 or LunarLander-v3");
  }
  return c;
}

namespace {

constexpr auto kInt64Max = std::numeric_limits<std::int64_t>::max();

// One key of a config file and how it is read into what it sets. Adding a key is one entry
// here (and its field and check in OffGladiusConfig); the unknown-key message lists them all.
template <class Target>
struct TomlKey {
  const char* name;
  void (*read)(const TomlTable& table, const char* key, Target& target);
};

// Top-level keys that are not per replica.
const TomlKey<OffGladiusConfig> kConfigKeys[] = {
    {"gamma", [](const TomlTable& t, const char* k, OffGladiusConfig& c) { c.gamma = t.real(k); }},
    {"batch",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) {
       c.batch = t.integer<int>(k, 1, OffGladiusConfig::kMaxBatch);
     }},
    {"xi_steps",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) {
       c.xi_steps = t.integer<int>(k, 1, OffGladiusConfig::kMaxXiSteps);
     }},
    {"iterations",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) {
       c.iterations = t.integer<std::int64_t>(k, 0, OffGladiusConfig::kMaxIterations);
     }},
    {"hidden",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) {
       c.hidden = t.integer_list<int>(k, 1, MlpSpec::kMaxWidth,
                                      "an array of integers, e.g. [128, 128] ([] for a linear "
                                      "model)");
     }},
    {"layer_norm",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) { c.layer_norm = t.boolean(k); }},
    {"ensemble",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) {
       c.ensemble = t.integer<int>(k, 1, OffGladiusConfig::kMaxEnsemble);
     }},
    {"init_gain",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) { c.init_gain = t.real(k); }},
    {"log_every",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) {
       c.log_every = t.integer<std::int64_t>(k, 1, kInt64Max);
     }},
    {"schedule",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) {
       const std::string s = t.string(k);
       if (s != "constant" && s != "inverse_time") {
         t.fail(k, "must be \"constant\" or \"inverse_time\", not \"" + s + "\"");
       }
       c.schedule = s == "constant" ? StepSchedule::kConstant : StepSchedule::kInverseTime;
     }},
    {"schedule_c2",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) { c.schedule_c2 = t.real(k); }},
    {"average_window",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) {
       c.average_window = t.integer<std::int64_t>(k, 1, kInt64Max);
     }},
    {"mc_warm_start",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) {
       c.mc_warm_start = t.integer<std::int64_t>(k, 0, kInt64Max);
     }},
    {"adam_beta1",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) { c.adam.beta1 = t.real(k); }},
    {"adam_beta2",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) { c.adam.beta2 = t.real(k); }},
    {"adam_eps",
     [](const TomlTable& t, const char* k, OffGladiusConfig& c) { c.adam.eps = t.real(k); }},
};

// Per-replica keys: at the top level they are every replica's default, in a [[replica]] table
// that replica's own value.
const TomlKey<ReplicaConfig> kReplicaKeys[] = {
    {"seed",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) {
       r.seed = t.integer<std::uint64_t>(k, 0, static_cast<std::uint64_t>(kInt64Max));
     }},
    {"lr_q", [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.lr_q = t.real(k); }},
    {"lr_xi", [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.lr_xi = t.real(k); }},
    {"lambda", [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.lambda = t.real(k); }},
    {"debias_weight",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.debias_weight = t.real(k); }},
    {"huber", [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.huber = t.real(k); }},
    {"abs_residual",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.abs_residual = t.boolean(k); }},
    {"debias_cap",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.debias_cap = t.real(k); }},
    {"grad_clip",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.grad_clip = t.real(k); }},
    {"weight_decay",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.weight_decay = t.real(k); }},
    {"lr_decay",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.lr_decay = t.real(k); }},
    {"average_q",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.average_q = t.boolean(k); }},
    {"support_filter",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) { r.support_filter = t.real(k); }},
    {"init_bias",
     [](const TomlTable& t, const char* k, ReplicaConfig& r) {
       // A number, or "auto": the dataset's mean reward / (1 - gamma).
       if (const auto text = t.table().get_as<std::string>(k)) {
         if (*text != "auto") t.fail(k, "must be a number or \"auto\", not \"" + *text + "\"");
         r.init_bias_from_data = true;
         return;
       }
       r.init_bias = t.real(k);
       r.init_bias_from_data = false;
     }},
};

constexpr const char* kReplicaTables = "replica";

template <class Target, std::size_t N>
bool read_key(const TomlKey<Target> (&keys)[N], const TomlTable& table, const std::string& key,
              Target& target) {
  for (const TomlKey<Target>& k : keys) {
    if (key == k.name) {
      k.read(table, k.name, target);
      return true;
    }
  }
  return false;
}

template <class Target, std::size_t N>
std::string names_of(const TomlKey<Target> (&keys)[N]) {
  std::string out;
  for (const TomlKey<Target>& k : keys) out += std::string(out.empty() ? "" : ", ") + k.name;
  return out;
}

// The keys of one [[replica]] table, over the top-level defaults.
ReplicaConfig read_replica_table(const TomlTable& table, ReplicaConfig r) {
  for (const auto& [key, value] : table.table()) {
    if (!read_key(kReplicaKeys, table, key, r)) {
      table.fail(key, "is unknown in a [[replica]] table (known: " + names_of(kReplicaKeys) + ")");
    }
  }
  return r;
}

}  // namespace

OffGladiusConfig load_config_toml(const std::filesystem::path& file, OffGladiusConfig base) {
  const std::string where = file.string();
  const TomlTable root(read_toml_file(file, "config file"), where);
  ReplicaConfig top = base.replicas.empty() ? ReplicaConfig{} : base.replicas.front();
  for (const auto& [key, value] : root.table()) {
    if (key == kReplicaTables) continue;
    if (!read_key(kConfigKeys, root, key, base) && !read_key(kReplicaKeys, root, key, top)) {
      throw std::invalid_argument(where + ": unknown key '" + key +
                                  "' (known: " + names_of(kConfigKeys) + ", " +
                                  names_of(kReplicaKeys) + ", [[replica]])");
    }
  }
  if (root.has(kReplicaTables)) {
    const auto tables = root.table().get_table_array(kReplicaTables);
    if (!tables) {
      root.fail(kReplicaTables, "must be [[replica]] tables, found " + root.kind(kReplicaTables));
    }
    base.replicas.clear();
    for (const auto& table : *tables) {
      const TomlTable replica(table,
                              where + " [[replica]] " + std::to_string(base.replicas.size()));
      base.replicas.push_back(read_replica_table(replica, top));
    }
  } else {
    // ensemble = K without [[replica]] tables: the one run is K members with consecutive seeds,
    // as --ensemble K makes it.
    base.replicas.clear();
    for (int m = 0; m < base.ensemble; ++m) {
      if (top.seed > std::numeric_limits<std::uint64_t>::max() - static_cast<std::uint64_t>(m)) {
        throw std::invalid_argument(where + ": seed " + std::to_string(top.seed) +
                                    " with ensemble = " + std::to_string(base.ensemble) +
                                    " runs past the largest seed");
      }
      base.replicas.push_back(top);
      base.replicas.back().seed = top.seed + static_cast<std::uint64_t>(m);
    }
  }
  try {
    base.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(where + ": " + e.what());
  }
  return base;
}

}  // namespace gladius
