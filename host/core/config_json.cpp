#include "host/core/config_json.hpp"

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "host/core/json_fields.hpp"

namespace gladius {

nlohmann::json trainer_config_to_json(const TrainerConfig& c) {
  nlohmann::json replicas = nlohmann::json::array();
  for (const ReplicaConfig& r : c.replicas) {
    replicas.push_back({{"seed", r.seed},
                        {"lr_q", float_json(r.lr_q)},
                        {"lr_xi", float_json(r.lr_xi)},
                        {"lambda", float_json(r.lambda)},
                        {"debias_weight", float_json(r.debias_weight)},
                        {"huber", float_json(r.huber)},
                        {"abs_residual", r.abs_residual},
                        {"debias_cap", float_json(r.debias_cap)},
                        {"grad_clip", float_json(r.grad_clip)},
                        {"weight_decay", float_json(r.weight_decay)},
                        {"lr_decay", float_json(r.lr_decay)},
                        {"init_bias", float_json(r.init_bias)},
                        {"init_bias_from_data", r.init_bias_from_data},
                        {"average_q", r.average_q},
                        {"support_filter", float_json(r.support_filter)}});
  }
  return {{"gamma", float_json(c.gamma)},
          {"batch", c.batch},
          {"iterations", c.iterations},
          {"hidden", c.hidden},
          {"layer_norm", c.layer_norm},
          {"init_gain", float_json(c.init_gain)},
          {"adam_beta1", float_json(c.adam.beta1)},
          {"adam_beta2", float_json(c.adam.beta2)},
          {"adam_eps", float_json(c.adam.eps)},
          {"log_every", c.log_every},
          {"replicas", replicas},
          {"ensemble", c.ensemble}};
}

nlohmann::json config_to_json(const OffGladiusConfig& c) {
  nlohmann::json j = trainer_config_to_json(c);
  j["xi_steps"] = c.xi_steps;
  j["schedule"] = c.schedule == StepSchedule::kInverseTime ? "inverse_time" : "constant";
  j["schedule_c2"] = float_json(c.schedule_c2);
  j["average_window"] = c.average_window;
  j["mc_warm_start"] = c.mc_warm_start;
  return j;
}

TrainerConfig trainer_config_from_json(const nlohmann::json& j) {
  constexpr auto kInt = std::numeric_limits<int>::max();
  constexpr auto kInt64 = std::numeric_limits<std::int64_t>::max();
  TrainerConfig c;
  c.gamma = json_float(j, "gamma");
  c.batch = json_integer<int>(j, "batch", std::numeric_limits<int>::min(), kInt);
  c.iterations = json_integer<std::int64_t>(j, "iterations", -kInt64 - 1, kInt64);
  const nlohmann::json& hidden = json_member(j, "hidden");
  if (!hidden.is_array()) throw std::invalid_argument("hidden must be a list of layer widths");
  c.hidden.clear();
  for (std::size_t i = 0; i < hidden.size(); ++i) {
    const std::string key = "hidden[" + std::to_string(i) + "]";
    c.hidden.push_back(json_integer<int>(nlohmann::json{{key, hidden[i]}}, key, 1, kInt));
  }
  // Layer norm came later: a record without it ran plain networks.
  optional_json_bool(j, "layer_norm", c.layer_norm);
  c.init_gain = json_float(j, "init_gain");
  c.adam.beta1 = json_float(j, "adam_beta1");
  c.adam.beta2 = json_float(j, "adam_beta2");
  c.adam.eps = json_float(j, "adam_eps");
  c.log_every = json_integer<std::int64_t>(j, "log_every", -kInt64 - 1, kInt64);
  const nlohmann::json& replicas = json_member(j, "replicas");
  if (!replicas.is_array()) throw std::invalid_argument("replicas must be a list");
  c.replicas.clear();
  for (const auto& entry : replicas) {
    ReplicaConfig r;
    r.seed =
        json_integer<std::uint64_t>(entry, "seed", 0, std::numeric_limits<std::uint64_t>::max());
    r.lr_q = json_float(entry, "lr_q");
    r.lr_xi = json_float(entry, "lr_xi");
    r.lambda = json_float(entry, "lambda");
    // The stabilisers came later: a record without them ran the paper's defaults.
    auto optional_float = [&](const char* key, float& out) {
      if (entry.is_object() && entry.contains(key)) out = json_float(entry, key);
    };
    optional_float("debias_weight", r.debias_weight);
    optional_float("huber", r.huber);
    optional_json_bool(entry, "abs_residual", r.abs_residual);
    optional_float("debias_cap", r.debias_cap);
    optional_float("grad_clip", r.grad_clip);
    optional_float("weight_decay", r.weight_decay);
    optional_float("lr_decay", r.lr_decay);
    optional_float("init_bias", r.init_bias);
    optional_json_bool(entry, "init_bias_from_data", r.init_bias_from_data);
    optional_json_bool(entry, "average_q", r.average_q);
    optional_float("support_filter", r.support_filter);
    c.replicas.push_back(r);
  }
  // Seed ensembles came later: a record without them evaluated every replica alone.
  if (j.contains("ensemble")) {
    c.ensemble = json_integer<int>(j, "ensemble", std::numeric_limits<int>::min(), kInt);
  }
  return c;
}

OffGladiusConfig config_from_json(const nlohmann::json& j) {
  OffGladiusConfig c;
  static_cast<TrainerConfig&>(c) = trainer_config_from_json(j);
  c.xi_steps = json_integer<int>(j, "xi_steps", std::numeric_limits<int>::min(),
                                 std::numeric_limits<int>::max());
  const std::string schedule = json_string(j, "schedule");
  if (schedule != "constant" && schedule != "inverse_time") {
    throw std::invalid_argument("schedule is '" + schedule +
                                "', expected constant or inverse_time");
  }
  c.schedule = schedule == "inverse_time" ? StepSchedule::kInverseTime : StepSchedule::kConstant;
  c.schedule_c2 = json_float(j, "schedule_c2");
  // Iterate averaging came later: a record without it ran no replica that averages.
  if (j.is_object() && j.contains("average_window")) {
    c.average_window =
        json_integer<std::int64_t>(j, "average_window", std::numeric_limits<std::int64_t>::min(),
                                   std::numeric_limits<std::int64_t>::max());
  }
  // So did the return-to-go warm start: a record without it had none.
  if (j.is_object() && j.contains("mc_warm_start")) {
    c.mc_warm_start =
        json_integer<std::int64_t>(j, "mc_warm_start", std::numeric_limits<std::int64_t>::min(),
                                   std::numeric_limits<std::int64_t>::max());
  }
  return c;
}

}  // namespace gladius
