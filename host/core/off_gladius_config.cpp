#include <cpptoml.h>

#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

#include "gladius/off_gladius_config.hpp"

namespace gladius {
namespace {

template <class T>
std::string str(T value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void check(bool ok, const std::string& field, const std::string& value,
           const std::string& expected) {
  if (!ok) {
    throw std::invalid_argument(field + " = " + value + " is invalid: expected " + expected);
  }
}

bool positive_finite(float x) {
  return std::isfinite(x) && x > 0;
}

}  // namespace

void OffGladiusConfig::validate() const {
  check(std::isfinite(gamma) && gamma >= 0 && gamma < 1, "gamma", str(gamma),
        "a discount in [0, 1)");
  check(batch > 0, "batch", str(batch), "a positive batch size");
  check(xi_steps >= 1, "xi_steps", str(xi_steps), "at least 1 ascent step per iteration");
  check(iterations >= 0, "iterations", str(iterations), "a non-negative count");
  check(log_every >= 1, "log_every", str(log_every), "a positive interval");
  check(positive_finite(init_gain), "init_gain", str(init_gain), "a positive gain");
  for (std::size_t i = 0; i < hidden.size(); ++i) {
    check(hidden[i] > 0, "hidden[" + str(i) + "]", str(hidden[i]), "a positive width");
  }
  check(adam.beta1 >= 0 && adam.beta1 < 1, "adam_beta1", str(adam.beta1), "a value in [0, 1)");
  check(adam.beta2 >= 0 && adam.beta2 < 1, "adam_beta2", str(adam.beta2), "a value in [0, 1)");
  check(positive_finite(adam.eps), "adam_eps", str(adam.eps), "a positive epsilon");
  check(std::isfinite(schedule_c2) && schedule_c2 >= 0, "schedule_c2", str(schedule_c2),
        "a non-negative offset");
  check(!replicas.empty(), "replicas", "[]", "at least one replica");
  for (std::size_t i = 0; i < replicas.size(); ++i) {
    const ReplicaConfig& r = replicas[i];
    const std::string prefix = replicas.size() == 1 ? "" : "replica[" + str(i) + "].";
    check(positive_finite(r.lr_q), prefix + "lr_q", str(r.lr_q), "a positive learning rate");
    check(positive_finite(r.lr_xi), prefix + "lr_xi", str(r.lr_xi), "a positive learning rate");
    check(positive_finite(r.lambda), prefix + "lambda", str(r.lambda), "a positive temperature");
    check(std::isfinite(r.debias_weight) && r.debias_weight >= 0 && r.debias_weight <= 1,
          prefix + "debias_weight", str(r.debias_weight), "a weight in [0, 1] (1: the paper)");
    check(std::isfinite(r.huber) && r.huber >= 0, prefix + "huber", str(r.huber),
          "a non-negative Huber threshold (0: squared residuals)");
    check(std::isfinite(r.grad_clip) && r.grad_clip >= 0, prefix + "grad_clip", str(r.grad_clip),
          "a non-negative clipping value (0: off)");
    check(std::isfinite(r.weight_decay) && r.weight_decay >= 0 && r.weight_decay < 1,
          prefix + "weight_decay", str(r.weight_decay), "a decoupled weight decay in [0, 1)");
    check(std::isfinite(r.lr_decay) && r.lr_decay >= 0 && r.lr_decay <= 1, prefix + "lr_decay",
          str(r.lr_decay), "a decay rate k in [0, 1] of lr / (1 + k t) (0: off)");
    check(std::isfinite(r.init_bias), prefix + "init_bias", str(r.init_bias), "a finite value");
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

// Reads the keys of `table` that describe one replica into r; returns the keys it consumed.
void read_replica(const cpptoml::table& table, ReplicaConfig& r, const std::string& where) {
  if (auto v = table.get_as<int64_t>("seed")) {
    if (*v < 0) throw std::invalid_argument(where + ": seed must be non-negative");
    r.seed = static_cast<std::uint64_t>(*v);
  }
  if (auto v = table.get_as<double>("lr_q")) r.lr_q = static_cast<float>(*v);
  if (auto v = table.get_as<double>("lr_xi")) r.lr_xi = static_cast<float>(*v);
  if (auto v = table.get_as<double>("lambda")) r.lambda = static_cast<float>(*v);
  if (auto v = table.get_as<double>("debias_weight")) r.debias_weight = static_cast<float>(*v);
  if (auto v = table.get_as<double>("huber")) r.huber = static_cast<float>(*v);
  if (table.contains("abs_residual")) {
    auto v = table.get_as<bool>("abs_residual");
    if (!v) throw std::invalid_argument(where + ": abs_residual must be true or false");
    r.abs_residual = *v;
  }
  if (auto v = table.get_as<double>("grad_clip")) r.grad_clip = static_cast<float>(*v);
  if (auto v = table.get_as<double>("weight_decay")) r.weight_decay = static_cast<float>(*v);
  if (auto v = table.get_as<double>("lr_decay")) r.lr_decay = static_cast<float>(*v);
  if (table.contains("init_bias")) {
    if (auto v = table.get_as<double>("init_bias")) {
      r.init_bias = static_cast<float>(*v);
      r.init_bias_from_data = false;
    } else if (auto t = table.get_as<std::string>("init_bias"); t && *t == "auto") {
      r.init_bias_from_data = true;
    } else {
      throw std::invalid_argument(where + ": init_bias must be a number or \"auto\"");
    }
  }
}

}  // namespace

OffGladiusConfig load_config_toml(const std::filesystem::path& file, OffGladiusConfig base) {
  const std::string where = file.string();
  std::shared_ptr<cpptoml::table> root;
  try {
    root = cpptoml::parse_file(where);
  } catch (const cpptoml::parse_exception& e) {
    throw std::invalid_argument(where + ": not valid TOML: " + e.what());
  }
  static const std::set<std::string> kKnown = {
      "gamma",     "batch",        "xi_steps",    "iterations",   "hidden",     "init_gain",
      "log_every", "schedule",     "schedule_c2", "adam_beta1",   "adam_beta2", "adam_eps",
      "seed",      "lr_q",         "lr_xi",       "lambda",       "replica",    "debias_weight",
      "huber",     "abs_residual", "grad_clip",   "weight_decay", "lr_decay"};
  for (const auto& [key, value] : *root) {
    if (!kKnown.count(key)) {
      throw std::invalid_argument(
          where + ": unknown key '" + key +
          "' (known: gamma, batch, xi_steps, iterations, hidden, "
          "init_gain, log_every, schedule, schedule_c2, adam_beta1, "
          "adam_beta2, adam_eps, seed, lr_q, lr_xi, lambda, debias_weight, "
          "huber, abs_residual, grad_clip, weight_decay, lr_decay, init_bias, "
          "[[replica]])");
    }
    const bool numeric = key != "hidden" && key != "schedule" && key != "replica" &&
                         key != "abs_residual" && key != "init_bias";
    if (numeric && !value->is_value()) {
      throw std::invalid_argument(where + ": key '" + key + "' must be a number");
    }
  }
  auto get_double = [&](const char* key, float& out) {
    if (!root->contains(key)) return;
    auto v = root->get_as<double>(key);
    if (!v) throw std::invalid_argument(where + ": key '" + key + "' must be a number");
    out = static_cast<float>(*v);
  };
  auto get_int = [&](const char* key, auto& out) {
    if (!root->contains(key)) return;
    auto v = root->get_as<int64_t>(key);
    if (!v) throw std::invalid_argument(where + ": key '" + key + "' must be an integer");
    out = static_cast<std::remove_reference_t<decltype(out)>>(*v);
  };
  get_double("gamma", base.gamma);
  get_int("batch", base.batch);
  get_int("xi_steps", base.xi_steps);
  get_int("iterations", base.iterations);
  get_int("log_every", base.log_every);
  get_double("init_gain", base.init_gain);
  get_double("schedule_c2", base.schedule_c2);
  get_double("adam_beta1", base.adam.beta1);
  get_double("adam_beta2", base.adam.beta2);
  get_double("adam_eps", base.adam.eps);
  if (root->contains("hidden")) {
    auto widths = root->get_array_of<int64_t>("hidden");
    if (!widths) {
      throw std::invalid_argument(where +
                                  ": key 'hidden' must be an array of integers, e.g. [128, 128]"
                                  " ([] for a linear model)");
    }
    base.hidden.assign(widths->begin(), widths->end());
  }
  if (root->contains("schedule")) {
    auto s = root->get_as<std::string>("schedule");
    if (s && *s == "constant") {
      base.schedule = StepSchedule::kConstant;
    } else if (s && *s == "inverse_time") {
      base.schedule = StepSchedule::kInverseTime;
    } else {
      throw std::invalid_argument(where +
                                  ": key 'schedule' must be \"constant\" or \"inverse_time\"");
    }
  }
  ReplicaConfig top = base.replicas.empty() ? ReplicaConfig{} : base.replicas.front();
  read_replica(*root, top, where);
  if (auto list = root->get_table_array("replica")) {
    base.replicas.clear();
    int index = 0;
    for (const auto& table : *list) {
      ReplicaConfig r = top;
      read_replica(*table, r, where + " [[replica]] " + std::to_string(index++));
      base.replicas.push_back(r);
    }
  } else {
    base.replicas = {top};
  }
  try {
    base.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(where + ": " + e.what());
  }
  return base;
}

}  // namespace gladius
