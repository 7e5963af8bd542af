// Discrete CQL (Kumar et al. 2020; d3rlpy's DiscreteCQL) written once against the Backend, on
// the same networks, sampler, optimizer, replicas and graph replay as Off-GLADIUS.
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

struct CqlConfig {
  // The settings CQL shares with Off-GLADIUS: gamma, batch, iterations, hidden, init_gain,
  // adam, log_every and the replicas, of which CQL reads seed and lr_q (its one learning rate)
  // and keeps lambda only as the temperature of softmax evaluation; xi_steps, lr_xi and the
  // step schedule are unused (CQL uses constant-step Adam).
  OffGladiusConfig common;
  float alpha = 1.0f;                       // weight of the conservative term
  std::int64_t target_update_every = 8000;  // hard target update period (d3rlpy's default)

  // Throws std::invalid_argument naming the field and the accepted range.
  void validate() const;

  // Defaults per environment: Off-GLADIUS's networks and iterations for "CartPole-v1",
  // "Acrobot-v1", "LunarLander-v3" with the CQL values of the Off-GLADIUS paper's baselines
  // (see cql_trainer.cpp); library defaults for anything else.
  static CqlConfig paper_defaults(const std::string& env_id);
};

class CqlTrainer {
 public:
  // Uploads the dataset, initialises every replica's Q exactly like Off-GLADIUS's Q (same seed
  // streams) and copies it into the target network. The backend must outlive the trainer.
  CqlTrainer(Backend& backend, const Dataset& data, CqlConfig config);
  ~CqlTrainer();
  CqlTrainer(const CqlTrainer&) = delete;
  CqlTrainer& operator=(const CqlTrainer&) = delete;

  // Runs `n` gradient steps without reading anything back. The target network is refreshed
  // (target = Q) after every iteration that is a multiple of target_update_every.
  void train(std::int64_t n);
  // Copies the accumulated metrics back, resets them, and returns their means: descent_loss is
  // the CQL loss (TD + alpha * conservative), ascent_loss the conservative term alone.
  TrainingMetrics read_metrics();

  std::int64_t iteration() const { return iteration_; }
  const CqlConfig& config() const { return config_; }
  const MlpLayout& q_layout() const { return q_layout_; }
  int replicas() const { return static_cast<int>(config_.common.replicas.size()); }

  // q_* hold the Q network and its Adam state; xi_params the target network (its xi_adam_*
  // are zeros), so a checkpoint keeps the Off-GLADIUS layout.
  ReplicaState state(int replica) const;
  // Every replica's acting network (R x q_layout().stride() floats), in one copy: what an
  // evaluation needs, without the rest of state().
  std::vector<float> q_params() const;
  void restore(int replica, const ReplicaState& state);
  void set_iteration(std::int64_t iteration);

  // Q(s, .) of one replica for `rows` observations (host arrays), computed on the backend.
  std::vector<float> evaluate_q(int replica, const std::vector<float>& obs, int rows) const;

 private:
  struct Buffers;
  void iteration_body();
  void update_target();

  Backend& backend_;
  CqlConfig config_;
  MlpLayout q_layout_;
  int num_actions_ = 0;
  std::int64_t iteration_ = 0;
  std::string graph_key_;
  std::unique_ptr<Buffers> buffers_;
};

// Checkpoint of the trainer's current state, algo "cql" (alpha and the target period in its
// algo_settings).
Checkpoint make_checkpoint(const CqlTrainer& trainer);

}  // namespace gladius
