// The Off-GLADIUS scheduler: paper Algorithm 1 written once against the Backend
// (docs/DESIGN.md section 1.10). Networks: "q" (the acting network) and "xi".
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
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

  // Gradient norms of the last Q and xi updates and greedy-action shares on `probe_obs`.
  std::optional<ProbeDiagnostics> probe(const std::vector<float>& probe_obs,
                                        int rows) const override;

 private:
  struct Buffers;
  // One iteration: sample_batches, xi_steps ascent steps, one descent step.
  void iteration_body() override;
  // Draws the iteration's xi_steps + 1 batches and runs the frozen Q on the xi-step batches' s'.
  void sample_batches();
  void ascent_step(int k);
  void descent_step();

  OffGladiusConfig config_;
  int num_actions_ = 0;
  Network q_, xi_;
  std::unique_ptr<Buffers> buffers_;
};

}  // namespace gladius
