#include "gladius/off_gladius_presets.hpp"

#include <stdexcept>

namespace gladius {

OffGladiusPreset parse_off_gladius_preset(std::string_view name) {
  if (name == "paper") return OffGladiusPreset::kPaper;
  if (name == "stable") return OffGladiusPreset::kStable;
  if (name == "authors") return OffGladiusPreset::kAuthors;
  throw std::invalid_argument("unknown preset '" + std::string(name) +
                              "': expected paper, stable or authors");
}

std::string preset_name(OffGladiusPreset preset) {
  switch (preset) {
    case OffGladiusPreset::kPaper:
      return "paper";
    case OffGladiusPreset::kStable:
      return "stable";
    case OffGladiusPreset::kAuthors:
      return "authors";
  }
  return "paper";
}

void apply_off_gladius_preset(OffGladiusPreset preset, OffGladiusConfig& config,
                              const std::string& env_id) {
  switch (preset) {
    case OffGladiusPreset::kPaper:
      return;
    case OffGladiusPreset::kStable:
      // docs/REPRODUCTION.md section 2: Algorithm 1 unchanged, with Q and xi starting at the
      // dataset's reward level mean(r) / (1 - gamma) instead of 0. Residual-gradient descent
      // moves the common level of Q with (1 - gamma)^2 times the curvature of a single entry,
      // so from 0 it barely gets there in the paper's budget, and along that nearly flat
      // direction the bias correction can push Q up unopposed. Not on CartPole-v1: its rewards
      // are +1, so Q's drift from 0 goes the right way, while from the reward level (100) the
      // terminal rows pull it down and the policy lags (section 2.3c); on the device's five
      // seeds the level ended at 468.5 where Algorithm 1 from 0 ended at 475.2 (section 4.1).
      if (env_id != "CartPole-v1") {
        for (ReplicaConfig& r : config.replicas) r.init_bias_from_data = true;
      }
      // LunarLander's values span about +-800, eight times Acrobot's: at the paper's lr_q 3e-4
      // the TD term is still falling at 50k, a constant 1e-3 diverges by 20k, and 1e-3 decayed
      // as lr / (1 + 1e-4 t) (a quarter of it at 30k) trains stably and ahead on every seed
      // measured (docs/REPRODUCTION.md section 2.6). Three quarters of the correction with the
      // iterate average and k = 3e-4 was ahead on four seeds but collapsed on two more (section
      // 2.10), so it is not part of the preset.
      if (env_id == "LunarLander-v3") {
        for (ReplicaConfig& r : config.replicas) {
          r.lr_q = 1e-3f;
          r.lr_decay = 1e-4f;
        }
      }
      // Where LunarLander's greedy policies fail, they leave the data: they pick actions the
      // data rarely takes in that state and reach states it does not hold. Acting only with the
      // actions a behaviour network gives at least 0.3 of its top probability lifted the
      // preset's Q by about 100 on every LunarLander replica measured and cost nothing on
      // Acrobot; training is unchanged (docs/REPRODUCTION.md section 2.7). CartPole-v1 is not
      // measured with it and keeps the plain greedy policy.
      if (env_id == "LunarLander-v3" || env_id == "Acrobot-v1") {
        for (ReplicaConfig& r : config.replicas) r.support_filter = 0.3f;
      }
      return;
    case OffGladiusPreset::kAuthors:
      // The authors' public code (gym_tuned.json): gamma 0.95, three hidden layers of 128,
      // batch 512, one xi step per Q step, lr 3e-4 for both networks decayed as
      // lr / (1 + 1e-5 t), gradient values clipped at 1, AdamW weight decay 1e-4, the mean
      // absolute value of the row residual, the bias correction set to 0 and a plain
      // logsumexp (temperature 1). Not expressible here: their LayerNorm and their shared
      // trunk with two heads. Iterations stay the environment's.
      config.gamma = 0.95f;
      config.hidden = {128, 128, 128};
      config.batch = 512;
      config.xi_steps = 1;
      for (ReplicaConfig& r : config.replicas) {
        r.lr_q = 3e-4f;
        r.lr_xi = 3e-4f;
        r.lambda = 1.0f;
        r.debias_weight = 0.0f;
        r.abs_residual = true;
        r.grad_clip = 1.0f;
        r.weight_decay = 1e-4f;
        r.lr_decay = 1e-5f;
      }
      return;
  }
}

}  // namespace gladius
