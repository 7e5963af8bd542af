// The Off-GLADIUS scheduler: paper Algorithm 1 written once against the Backend.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/dataset.hpp"
#include "gladius/mlp.hpp"
#include "gladius/off_gladius_config.hpp"

namespace gladius {

// Per-replica means over the iterations since the last read.
struct TrainingMetrics {
  std::int64_t iteration = 0;  // iterations completed so far
  std::vector<double> descent_loss;
  std::vector<double> ascent_loss;
  std::vector<double> mean_q;
  // Off-GLADIUS's loss diagnostics (0 for the baselines): the means of the TD term rho(delta)
  // and of the bias-correction term gamma^2 rho(e) over the descent batches, the share of
  // descent rows whose loss was negative, and the largest |Q(s)[b]| of any descent batch.
  std::vector<double> td_term;
  std::vector<double> debias_term;
  std::vector<double> negative_rows;
  std::vector<double> max_abs_q;
};

// What a log interval reads besides the metrics (host copies; never inside the training loop):
// per replica, the L2 norms of the gradients of the last Q and xi updates, and the share of a
// fixed set of probe states on which each action is greedy (argmax Q), to see a policy collapse
// or swing.
struct ProbeDiagnostics {
  std::vector<double> q_grad_norm;
  std::vector<double> xi_grad_norm;
  std::vector<std::vector<double>> greedy_share;  // replica x action
};

// Network parameters and Adam state of one replica, as a checkpoint stores them.
struct ReplicaState {
  std::vector<float> q_params, q_adam_m, q_adam_v;
  std::vector<float> xi_params, xi_adam_m, xi_adam_v;
};

class OffGladiusTrainer {
 public:
  // Uploads the dataset, initialises Q and xi of every replica (orthogonal, seeds derived from
  // the replica's seed) and their Adam state. The backend must outlive the trainer.
  OffGladiusTrainer(Backend& backend, const Dataset& data, OffGladiusConfig config);
  ~OffGladiusTrainer();
  OffGladiusTrainer(const OffGladiusTrainer&) = delete;
  OffGladiusTrainer& operator=(const OffGladiusTrainer&) = delete;

  // Runs `n` ascent-descent iterations without reading anything back.
  void train(std::int64_t n);
  // Copies the accumulated metrics back, resets them, and returns their means.
  TrainingMetrics read_metrics();

  std::int64_t iteration() const { return iteration_; }
  const OffGladiusConfig& config() const { return config_; }
  const MlpLayout& q_layout() const { return q_layout_; }
  const MlpLayout& xi_layout() const { return xi_layout_; }
  int replicas() const { return static_cast<int>(config_.replicas.size()); }

  ReplicaState state(int replica) const;
  // Every replica's acting network (R x q_layout().stride() floats), in one copy: what an
  // evaluation needs, without the rest of state().
  std::vector<float> q_params() const;
  // Restores a replica (e.g. from a checkpoint); `iteration` is where training resumes.
  void restore(int replica, const ReplicaState& state);
  void set_iteration(std::int64_t iteration);

  // Gradient norms and greedy-action shares on `probe_obs` (rows x obs_dim floats).
  ProbeDiagnostics probe(const std::vector<float>& probe_obs, int rows) const;

  // Q(s, .) of one replica for `rows` observations (host arrays), computed on the backend.
  std::vector<float> evaluate_q(int replica, const std::vector<float>& obs, int rows) const;

 private:
  struct Buffers;
  // One iteration: sample_batches, xi_steps ascent steps, one descent step.
  void iteration_body();
  // Draws the iteration's xi_steps + 1 batches and runs the frozen Q on the xi-step batches' s'.
  void sample_batches();
  void ascent_step(int k);
  void descent_step();
  int batches_per_iteration() const;

  Backend& backend_;
  OffGladiusConfig config_;
  MlpLayout q_layout_;
  MlpLayout xi_layout_;
  int num_actions_ = 0;
  std::int64_t iteration_ = 0;
  std::string graph_key_;
  std::unique_ptr<Buffers> buffers_;
};

// Forward of one network (params on the backend) over host observations; returns
// rows x output_dim values on the host.
std::vector<float> evaluate_mlp(Backend& backend, const MlpLayout& layout, const float* params,
                                const std::vector<float>& obs, int rows);

}  // namespace gladius
