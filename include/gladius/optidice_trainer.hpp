// OptiDICE for discrete actions (Lee et al. 2021) written once against the Backend, on the same
// networks, sampler, optimizer, replicas and graph replay as Off-GLADIUS. Three networks per
// replica: the value nu (obs -> 1), the w network e_phi (obs -> A; w = (f')^-1(e_phi / alpha)),
// and the policy (obs -> A logits) extracted by weighted behaviour cloning.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/dataset.hpp"
#include "gladius/mlp.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/off_gladius_trainer.hpp"

namespace gladius {

struct OptiDiceConfig {
  // Shared with Off-GLADIUS: gamma, batch, iterations, hidden, init_gain, adam, log_every and
  // the replicas, of which OptiDICE reads seed, lr_q (the nu and policy learning rate) and
  // lr_xi (the w network's); lambda stays 1, so softmax evaluation runs the policy itself.
  OffGladiusConfig common;
  float alpha = 1.0f;  // weight of the f-divergence regulariser

  // Throws std::invalid_argument naming the field and the accepted range.
  void validate() const;

  // The Off-GLADIUS paper's OptiDICE values for "CartPole-v1", "Acrobot-v1",
  // "LunarLander-v3": batch 1024, alpha 1, lr_v 3e-4, lr_w 3e-3 on LunarLander and 3e-4 on the
  // others; networks and iterations as Off-GLADIUS.
  static OptiDiceConfig paper_defaults(const std::string& env_id);
};

class OptiDiceTrainer {
 public:
  // Uploads the dataset and its episode-start states (the s0 of the nu loss: row 0 and every
  // row after a termination or truncation), and initialises the three networks of every
  // replica. The backend must outlive the trainer.
  OptiDiceTrainer(Backend& backend, const Dataset& data, OptiDiceConfig config);
  ~OptiDiceTrainer();
  OptiDiceTrainer(const OptiDiceTrainer&) = delete;
  OptiDiceTrainer& operator=(const OptiDiceTrainer&) = delete;

  void train(std::int64_t n);
  // descent_loss: the nu loss; ascent_loss: the w network's regression loss; mean_q: mean nu(s).
  TrainingMetrics read_metrics();

  std::int64_t iteration() const { return iteration_; }
  const OptiDiceConfig& config() const { return config_; }
  // The policy network: its logits are what `gladius q` prints as Q and greedy evaluation
  // maximises.
  const MlpLayout& q_layout() const { return policy_layout_; }
  const MlpLayout& nu_layout() const { return nu_layout_; }
  int replicas() const { return static_cast<int>(config_.common.replicas.size()); }

  // q_* hold the policy network and its Adam state, xi_* the nu network's. The w network is
  // not part of it, so a checkpoint evaluates but does not resume OptiDICE training.
  ReplicaState state(int replica) const;
  // Every replica's acting network (R x q_layout().stride() floats), in one copy: what an
  // evaluation needs, without the rest of state().
  std::vector<float> q_params() const;

  // Policy logits of one replica for `rows` observations (host arrays).
  std::vector<float> evaluate_q(int replica, const std::vector<float>& obs, int rows) const;

 private:
  struct Buffers;
  void iteration_body();

  Backend& backend_;
  OptiDiceConfig config_;
  MlpLayout nu_layout_, w_layout_, policy_layout_;
  int num_actions_ = 0;
  std::int64_t iteration_ = 0;
  std::string graph_key_;
  std::unique_ptr<Buffers> buffers_;
};

// Checkpoint of the trainer's current state, algo "optidice" (alpha in its algo_settings).
Checkpoint make_checkpoint(const OptiDiceTrainer& trainer);

}  // namespace gladius
