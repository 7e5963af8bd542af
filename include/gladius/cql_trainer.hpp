// Discrete CQL (Kumar et al. 2020; d3rlpy's DiscreteCQL) written once against the Backend, on
// the same networks, sampler, optimizer, replicas and graph replay as Off-GLADIUS
// (docs/DESIGN.md section 6.1). Networks: "q" (the acting network) and "target" (no optimizer).
#pragma once

#include <cstdint>
#include <memory>

#include "gladius/backend.hpp"
#include "gladius/cql_config.hpp"
#include "gladius/dataset.hpp"
#include "gladius/trainer.hpp"

namespace gladius {

class CqlTrainer final : public Trainer {
 public:
  // Uploads the dataset, initialises every replica's Q exactly like Off-GLADIUS's Q (same seed
  // streams) and copies it into the target network. The backend must outlive the trainer.
  CqlTrainer(Backend& backend, const Dataset& data, CqlConfig config);
  ~CqlTrainer() override;

  AlgoConfig algo_config() const override { return config_; }
  const TrainerConfig& common_config() const override { return config_.common; }
  const CqlConfig& config() const { return config_; }

  // Runs `n` gradient steps without reading anything back. The target network is refreshed
  // (target = Q) after every iteration that is a multiple of target_update_every. The metrics:
  // descent_loss is the CQL loss (TD + alpha * conservative), ascent_loss the conservative term.
  void train(std::int64_t n) override;

 private:
  struct Buffers;
  void iteration_body() override;
  void update_target();

  CqlConfig config_;
  int num_actions_ = 0;
  Network q_, target_;
  std::unique_ptr<Buffers> buffers_;
};

}  // namespace gladius
