// OptiDICE for discrete actions (Lee et al. 2021) written once against the Backend, on the same
// networks, sampler, optimizer, replicas and graph replay as Off-GLADIUS (docs/DESIGN.md
// section 6.2). Three networks per replica: "policy" (obs -> A logits, extracted by weighted
// behaviour cloning; the acting network, so `gladius q` prints its logits and greedy evaluation
// maximises them), "nu" (the value, obs -> 1) and "w" (e_phi, obs -> A;
// w = (f')^-1(e_phi / alpha)).
#pragma once

#include <memory>

#include "gladius/backend.hpp"
#include "gladius/dataset.hpp"
#include "gladius/mlp.hpp"
#include "gladius/optidice_config.hpp"
#include "gladius/trainer.hpp"

namespace gladius {

class OptiDiceTrainer final : public Trainer {
 public:
  // Uploads the dataset and its episode-start states (the s0 of the nu loss: row 0 and every
  // row after a termination or truncation), and initialises the three networks of every
  // replica. The backend must outlive the trainer. The metrics: descent_loss is the nu loss,
  // ascent_loss the w network's regression loss, mean_q the mean nu(s).
  OptiDiceTrainer(Backend& backend, const Dataset& data, OptiDiceConfig config);
  ~OptiDiceTrainer() override;

  AlgoConfig algo_config() const override { return config_; }
  const TrainerConfig& common_config() const override { return config_.common; }
  const OptiDiceConfig& config() const { return config_; }
  const MlpLayout& nu_layout() const { return nu_.layout; }

 private:
  struct Buffers;
  void iteration_body() override;

  OptiDiceConfig config_;
  int num_actions_ = 0;
  Network policy_, nu_, w_;
  std::unique_ptr<Buffers> buffers_;
};

}  // namespace gladius
