// The algorithm registry (gladius/trainer.hpp, docs/DESIGN.md section 10): one entry per
// algorithm, the only place that lists them.
#include "host/core/algorithm_registry.hpp"

#include <array>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "gladius/cql_trainer.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/optidice_trainer.hpp"
#include "host/core/config_json.hpp"
#include "host/core/json_fields.hpp"

namespace gladius {
namespace {

struct AlgoEntry {
  Algo algo;
  std::string_view name;
  std::string_view title;
  std::string_view divergence_hint;
  // Which per-replica values the algorithm reads beyond seed and lr_q (a sweep expands only
  // those, so no two runs train the same thing): lr_xi, and lambda in training (not only in
  // softmax evaluation).
  bool reads_lr_xi;
  bool trains_with_lambda;
  // The paper's (or the baseline's) settings for a paper environment.
  AlgoConfig (*paper_defaults)(const std::string& env_id);
  AlgoConfig library_defaults;
  std::unique_ptr<Trainer> (*make)(Backend& backend, const Dataset& data, const AlgoConfig& config);
  AlgoConfigJson (*to_json)(const AlgoConfig& config);
  AlgoConfig (*from_json)(const nlohmann::json& config, const nlohmann::json* settings);
};

const nlohmann::json& required_settings(const nlohmann::json* settings, std::string_view algo) {
  if (settings == nullptr || !settings->is_object()) {
    throw std::invalid_argument("algo_settings is missing; a " + std::string(algo) +
                                " record holds its settings there");
  }
  return *settings;
}

const std::array<AlgoEntry, 3> kAlgorithms = {{
    {Algo::kOffGladius, "off-gladius", "Off-GLADIUS", "lower --lr-q / --lr-xi or raise --lambda",
     true, true,
     [](const std::string& env) -> AlgoConfig { return OffGladiusConfig::paper_defaults(env); },
     OffGladiusConfig{},
     [](Backend& backend, const Dataset& data, const AlgoConfig& c) -> std::unique_ptr<Trainer> {
       return std::make_unique<OffGladiusTrainer>(backend, data, std::get<OffGladiusConfig>(c));
     },
     [](const AlgoConfig& c) {
       return AlgoConfigJson{config_to_json(std::get<OffGladiusConfig>(c))};
     },
     [](const nlohmann::json& config, const nlohmann::json*) -> AlgoConfig {
       return config_from_json(config);
     }},
    {Algo::kCql, "cql", "CQL", "lower --lr-q or --cql-alpha", false, false,
     [](const std::string& env) -> AlgoConfig { return CqlConfig::paper_defaults(env); },
     CqlConfig{},
     [](Backend& backend, const Dataset& data, const AlgoConfig& c) -> std::unique_ptr<Trainer> {
       return std::make_unique<CqlTrainer>(backend, data, std::get<CqlConfig>(c));
     },
     [](const AlgoConfig& c) {
       const CqlConfig& cql = std::get<CqlConfig>(c);
       return AlgoConfigJson{
           trainer_config_to_json(cql.common),
           {{"alpha", float_json(cql.alpha)}, {"target_update_every", cql.target_update_every}}};
     },
     [](const nlohmann::json& config, const nlohmann::json* settings) -> AlgoConfig {
       const nlohmann::json& s = required_settings(settings, "cql");
       CqlConfig c;
       c.common = trainer_config_from_json(config);
       c.alpha = json_float(s, "alpha");
       c.target_update_every = json_integer<std::int64_t>(s, "target_update_every", 1,
                                                          std::numeric_limits<std::int64_t>::max());
       return c;
     }},
    {Algo::kOptiDice, "optidice", "OptiDICE", "lower --lr-q / --lr-xi", true, false,
     [](const std::string& env) -> AlgoConfig { return OptiDiceConfig::paper_defaults(env); },
     OptiDiceConfig{},
     [](Backend& backend, const Dataset& data, const AlgoConfig& c) -> std::unique_ptr<Trainer> {
       return std::make_unique<OptiDiceTrainer>(backend, data, std::get<OptiDiceConfig>(c));
     },
     [](const AlgoConfig& c) {
       const OptiDiceConfig& o = std::get<OptiDiceConfig>(c);
       return AlgoConfigJson{trainer_config_to_json(o.common), {{"alpha", float_json(o.alpha)}}};
     },
     [](const nlohmann::json& config, const nlohmann::json* settings) -> AlgoConfig {
       const nlohmann::json& s = required_settings(settings, "optidice");
       OptiDiceConfig c;
       c.common = trainer_config_from_json(config);
       c.alpha = json_float(s, "alpha");
       return c;
     }},
}};

// Entry i is Algo(i), whose config is AlgoConfig's alternative i.
static_assert(std::variant_size_v<AlgoConfig> == 3);
static_assert(std::is_same_v<std::variant_alternative_t<0, AlgoConfig>, OffGladiusConfig>);
static_assert(std::is_same_v<std::variant_alternative_t<1, AlgoConfig>, CqlConfig>);
static_assert(std::is_same_v<std::variant_alternative_t<2, AlgoConfig>, OptiDiceConfig>);

const AlgoEntry& entry(Algo algo) {
  const auto i = static_cast<std::size_t>(algo);
  if (i >= kAlgorithms.size() || kAlgorithms[i].algo != algo) {
    throw std::logic_error("the algorithm registry is out of order");
  }
  return kAlgorithms[i];
}

}  // namespace

Algo algo_of(const AlgoConfig& config) {
  return static_cast<Algo>(config.index());
}

const TrainerConfig& common_config(const AlgoConfig& config) {
  return std::visit(
      [](const auto& c) -> const TrainerConfig& {
        if constexpr (std::is_base_of_v<TrainerConfig, std::decay_t<decltype(c)>>) {
          return c;
        } else {
          return c.common;
        }
      },
      config);
}

TrainerConfig& common_config(AlgoConfig& config) {
  return const_cast<TrainerConfig&>(common_config(static_cast<const AlgoConfig&>(config)));
}

void validate(const AlgoConfig& config) {
  std::visit([](const auto& c) { c.validate(); }, config);
}

const std::vector<Algo>& all_algos() {
  static const std::vector<Algo> algos = [] {
    std::vector<Algo> out;
    for (const AlgoEntry& e : kAlgorithms) out.push_back(e.algo);
    return out;
  }();
  return algos;
}

std::string_view algo_name(Algo algo) {
  return entry(algo).name;
}

std::string_view algo_title(Algo algo) {
  return entry(algo).title;
}

std::string_view divergence_hint(Algo algo) {
  return entry(algo).divergence_hint;
}

bool reads_lr_xi(Algo algo) {
  return entry(algo).reads_lr_xi;
}

bool trains_with_lambda(Algo algo) {
  return entry(algo).trains_with_lambda;
}

std::string algo_choices() {
  std::string out;
  for (std::size_t i = 0; i < kAlgorithms.size(); ++i) {
    if (i > 0) out += i + 1 == kAlgorithms.size() ? " or " : ", ";
    out += kAlgorithms[i].name;
  }
  return out;
}

Algo parse_algo(std::string_view name) {
  for (const AlgoEntry& e : kAlgorithms) {
    if (e.name == name) return e.algo;
  }
  throw std::invalid_argument("unknown algo '" + std::string(name) + "' (expected " +
                              algo_choices() + ")");
}

bool is_paper_env(const std::string& env_id) {
  return env_id == "CartPole-v1" || env_id == "Acrobot-v1" || env_id == "LunarLander-v3";
}

AlgoConfig default_algo_config(Algo algo, const std::string& env_id) {
  const AlgoEntry& e = entry(algo);
  return is_paper_env(env_id) ? e.paper_defaults(env_id) : e.library_defaults;
}

std::unique_ptr<Trainer> make_trainer(Backend& backend, const Dataset& data,
                                      const AlgoConfig& config) {
  return entry(algo_of(config)).make(backend, data, config);
}

AlgoConfigJson algo_config_to_json(const AlgoConfig& config) {
  return entry(algo_of(config)).to_json(config);
}

AlgoConfig algo_config_from_json(Algo algo, const nlohmann::json& config,
                                 const nlohmann::json* settings) {
  return entry(algo).from_json(config, settings);
}

}  // namespace gladius
