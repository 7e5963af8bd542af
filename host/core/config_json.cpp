#include "host/core/config_json.hpp"

namespace gladius {

nlohmann::json config_to_json(const OffGladiusConfig& c) {
  nlohmann::json replicas = nlohmann::json::array();
  for (const ReplicaConfig& r : c.replicas) {
    replicas.push_back({{"seed", r.seed},
                        {"lr_q", r.lr_q},
                        {"lr_xi", r.lr_xi},
                        {"lambda", r.lambda},
                        {"debias_weight", r.debias_weight},
                        {"huber", r.huber},
                        {"abs_residual", r.abs_residual},
                        {"grad_clip", r.grad_clip},
                        {"weight_decay", r.weight_decay},
                        {"lr_decay", r.lr_decay},
                        {"init_bias", r.init_bias},
                        {"init_bias_from_data", r.init_bias_from_data}});
  }
  return {{"gamma", c.gamma},
          {"batch", c.batch},
          {"xi_steps", c.xi_steps},
          {"iterations", c.iterations},
          {"hidden", c.hidden},
          {"init_gain", c.init_gain},
          {"adam_beta1", c.adam.beta1},
          {"adam_beta2", c.adam.beta2},
          {"adam_eps", c.adam.eps},
          {"schedule", c.schedule == StepSchedule::kInverseTime ? "inverse_time" : "constant"},
          {"schedule_c2", c.schedule_c2},
          {"log_every", c.log_every},
          {"replicas", replicas}};
}

OffGladiusConfig config_from_json(const nlohmann::json& j) {
  OffGladiusConfig c;
  c.gamma = j.at("gamma").get<float>();
  c.batch = j.at("batch").get<int>();
  c.xi_steps = j.at("xi_steps").get<int>();
  c.iterations = j.at("iterations").get<std::int64_t>();
  c.hidden = j.at("hidden").get<std::vector<int>>();
  c.init_gain = j.at("init_gain").get<float>();
  c.adam.beta1 = j.at("adam_beta1").get<float>();
  c.adam.beta2 = j.at("adam_beta2").get<float>();
  c.adam.eps = j.at("adam_eps").get<float>();
  c.schedule = j.at("schedule").get<std::string>() == "inverse_time" ? StepSchedule::kInverseTime
                                                                     : StepSchedule::kConstant;
  c.schedule_c2 = j.at("schedule_c2").get<float>();
  c.log_every = j.at("log_every").get<std::int64_t>();
  c.replicas.clear();
  for (const auto& r : j.at("replicas")) {
    ReplicaConfig rc{r.at("seed").get<std::uint64_t>(), r.at("lr_q").get<float>(),
                     r.at("lr_xi").get<float>(), r.at("lambda").get<float>()};
    // The stabilisers came later: a record without them ran the paper's defaults.
    rc.debias_weight = r.value("debias_weight", rc.debias_weight);
    rc.huber = r.value("huber", rc.huber);
    rc.abs_residual = r.value("abs_residual", rc.abs_residual);
    rc.grad_clip = r.value("grad_clip", rc.grad_clip);
    rc.weight_decay = r.value("weight_decay", rc.weight_decay);
    rc.lr_decay = r.value("lr_decay", rc.lr_decay);
    rc.init_bias = r.value("init_bias", rc.init_bias);
    rc.init_bias_from_data = r.value("init_bias_from_data", rc.init_bias_from_data);
    c.replicas.push_back(rc);
  }
  return c;
}

}  // namespace gladius
