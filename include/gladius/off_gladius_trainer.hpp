// The Off-GLADIUS scheduler: paper Algorithm 1 written once against the Backend
// (docs/DESIGN.md section 1.10). Networks: "q" (the acting network) and "xi"; with iterate
// averaging (a replica's average_q, docs/DESIGN.md section 12.5) "q_average" (then the acting
// network, first), "q", "xi" and "q_sum", the window's running sum of Q; with the behaviour
// filter (a replica's support_filter, docs/DESIGN.md section 12.6) "behavior" last, the
// behaviour model pi_b fitted to the dataset's actions.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/dataset.hpp"
#include "gladius/mlp.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/trainer.hpp"

namespace gladius {

class OffGladiusTrainer final : public Trainer {
 public:
  // Uploads the dataset, initialises Q and xi of every replica (orthogonal, seeds derived from
  // the replica's seed) and their Adam state. The backend must outlive the trainer.
  OffGladiusTrainer(Backend& backend, const Dataset& data, OffGladiusConfig config);
  ~OffGladiusTrainer() override;

  AlgoConfig algo_config() const override { return config_; }
  const TrainerConfig& common_config() const override { return config_; }
  const OffGladiusConfig& config() const { return config_; }
  const MlpLayout& xi_layout() const { return xi_.layout; }
  // The behaviour network, or null when no replica filters its actions.
  const Network* behavior() const { return behavior_.get(); }

  // Runs n iterations, those before config().mc_warm_start as warm-start iterations; with
  // iterate averaging, closes every averaging window it reaches and leaves the acting network
  // of each replica that does not average equal to its Q.
  void train(std::int64_t n) override;

  // Gradient norms of the last Q and xi updates and greedy-action shares on `probe_obs`.
  std::optional<ProbeDiagnostics> probe(const std::vector<float>& probe_obs,
                                        int rows) const override;
  // The base's restore; the behaviour network's cross-entropy mean then starts at the restored
  // iteration (its sum is a diagnostic, not part of the state).
  void restore_state(const TrainerState& state) override;

 private:
  struct Buffers;
  // One iteration: sample_batches, xi_steps ascent steps, one descent step.
  void iteration_body() override;
  // Draws the iteration's xi_steps + 1 batches and runs the frozen Q on the xi-step batches' s'.
  void sample_batches();
  void ascent_step(int k);
  void descent_step();
  // One cross-entropy step of the behaviour network on the descent batch's (s, a).
  void behavior_step();
  // train()'s iterations of one phase (the warm start or the Bellman descent).
  void run_iterations(std::int64_t n, std::string_view phase);
  // The acting network of every averaging replica becomes its window's mean; the sum restarts.
  void close_average_window();

  OffGladiusConfig config_;
  int num_actions_ = 0;
  Network q_, xi_;
  // Iterate averaging, only when some replica averages (else both null): the acting network and
  // the running sum of Q over the current window, neither trained by Adam.
  std::unique_ptr<Network> q_average_, q_sum_;
  // The behaviour filter's pi_b, only when some replica filters (else null). It reads the
  // sampled batches and nothing of Q or xi, so Q and xi train exactly as without it.
  std::unique_ptr<Network> behavior_;
  std::unique_ptr<Buffers> buffers_;
  // True while train() runs warm-start iterations: the body then samples the return-to-go as
  // rewards and descends with gamma 0 (captured as its own graph on CUDA).
  bool warm_phase_ = false;
};

}  // namespace gladius
