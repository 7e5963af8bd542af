// The trainer interface and the algorithm registry (docs/DESIGN.md sections 2.3 and 10).
//
// An algorithm is a scheduler written once against the Backend: a Trainer whose
// iteration_body() reads like the paper's algorithm, over Networks it registers. Everything
// else is the base's, written once for all algorithms: train(n) hands the body to
// Backend::repeat (a CUDA graph on the GPU), the metrics read-back, evaluation of the acting
// network, and the full state a checkpoint stores and a resumed run restores.
//
// The registry is the one place that knows the algorithms: Algo names them, AlgoConfig holds
// the settings of any one of them, and the functions below parse names, give per-environment
// defaults and build trainers. The CLI, sweeps, checkpoints and evaluation go through it, so
// adding an algorithm edits only this registry (Algo, AlgoConfig) and
// host/core/algorithm_registry.cpp.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/cql_config.hpp"
#include "gladius/dataset.hpp"
#include "gladius/mlp.hpp"
#include "gladius/network.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/optidice_config.hpp"
#include "gladius/trainer_config.hpp"
#include "gladius/trainer_state.hpp"
#include "gladius/training_metrics.hpp"

namespace gladius {

// The algorithms, in the order of AlgoConfig's alternatives.
enum class Algo { kOffGladius = 0, kCql = 1, kOptiDice = 2 };

// The settings of one run of any algorithm: alternative i is Algo(i)'s config.
using AlgoConfig = std::variant<OffGladiusConfig, CqlConfig, OptiDiceConfig>;

Algo algo_of(const AlgoConfig& config);
// The settings every algorithm shares, inside any algorithm's config.
const TrainerConfig& common_config(const AlgoConfig& config);
TrainerConfig& common_config(AlgoConfig& config);
// validate() of the config's algorithm.
void validate(const AlgoConfig& config);

// Every algorithm, in registry order.
const std::vector<Algo>& all_algos();
// "off-gladius", "cql", "optidice": the name on the command line, in grids and in checkpoints.
std::string_view algo_name(Algo algo);
// "Off-GLADIUS", "CQL", "OptiDICE": the name in messages.
std::string_view algo_title(Algo algo);
// The name back to its Algo; throws std::invalid_argument naming the known ones.
Algo parse_algo(std::string_view name);
// "off-gladius, cql or optidice", for messages.
std::string algo_choices();
// What to change when a run of `algo` diverges (its flags), for the CLI's error.
std::string_view divergence_hint(Algo algo);
// Whether the algorithm reads a replica's lr_xi (a second network's rate), and its lambda in
// training rather than only as the softmax evaluation temperature: what a sweep expands.
bool reads_lr_xi(Algo algo);
bool trains_with_lambda(Algo algo);

// True for the environments with published defaults: CartPole-v1, Acrobot-v1, LunarLander-v3.
bool is_paper_env(const std::string& env_id);
// The algorithm's settings for `env_id`: the paper's (or the baseline's) for a paper
// environment, else the library defaults.
AlgoConfig default_algo_config(Algo algo, const std::string& env_id);

class Trainer;
// A trainer of config's algorithm (validating it) on `data`; the backend must outlive it.
std::unique_ptr<Trainer> make_trainer(Backend& backend, const Dataset& data,
                                      const AlgoConfig& config);

class Trainer {
 public:
  virtual ~Trainer();
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  Algo algo() const { return algo_; }
  // The run's settings, as make_trainer takes them.
  virtual AlgoConfig algo_config() const = 0;
  virtual const TrainerConfig& common_config() const = 0;

  // Runs `n` iterations without reading anything back.
  virtual void train(std::int64_t n);
  // Copies the accumulated metrics back, resets them, and returns their means (what each slot
  // means per algorithm: docs/DESIGN.md section 6).
  TrainingMetrics read_metrics();
  // Loss diagnostics beyond the metrics, where the algorithm has them (Off-GLADIUS): gradient
  // norms and greedy-action shares on `probe_obs` (rows x obs_dim floats).
  virtual std::optional<ProbeDiagnostics> probe(const std::vector<float>& probe_obs,
                                                int rows) const;

  std::int64_t iteration() const { return iteration_; }
  int replicas() const { return replicas_; }

  // The acting network: the one `gladius q` prints and evaluation plays (Q, or OptiDICE's
  // policy). Its parameters of every replica (R x q_layout().stride() floats) in one copy.
  const MlpLayout& q_layout() const;
  std::vector<float> q_params() const;
  // The acting network's outputs of one replica for `rows` observations (host arrays).
  std::vector<float> evaluate_q(int replica, const std::vector<float>& obs, int rows) const;
  // The networks, acting network first.
  const std::vector<const Network*>& networks() const { return networks_; }
  const Network& network(std::string_view name) const;

  // Everything a resumed run needs (docs/DESIGN.md section 7): every network with its Adam
  // state, the iteration (the sampler's counter) and each network's Adam step count, and the
  // metric sums not read yet. Waits for the backend.
  TrainerState save_state() const;
  // Puts `state` back: a trainer built from the same config and data then continues exactly as
  // the one that saved it. Throws std::invalid_argument naming what does not match (a network
  // missing or of another shape, another replica count, a size).
  virtual void restore_state(const TrainerState& state);
  // The first two networks of one replica (gladius/trainer_state.hpp).
  ReplicaState state(int replica) const;

 protected:
  // `num_counters` device counters: [0] is the iteration, the rest the networks' Adam steps.
  Trainer(Backend& backend, Algo algo, int replicas, int num_counters);
  // One iteration, in backend operations only (it is captured as a graph on CUDA).
  virtual void iteration_body() = 0;
  // Runs the body `n` times through Backend::repeat and advances the iteration. A non-empty
  // `phase` names a variant of the body (the trainer's state selects it) that the CUDA backend
  // captures as a graph of its own.
  void repeat_iterations(std::int64_t n, std::string_view phase = {});
  // repeat_iterations(n, phase), stopping at every multiple of `period` to call `at_period_end`
  // there (CQL's target update, Off-GLADIUS's averaging window).
  void repeat_in_periods(std::int64_t n, std::int64_t period,
                         const std::function<void()>& at_period_end, std::string_view phase = {});
  // Adds a network to the state, in order; the first is the acting network.
  void register_network(const Network& network);
  std::int64_t* counters() const { return counters_.data(); }
  std::int64_t* iteration_counter() const { return counters_.data(); }
  float* metrics() const { return metrics_.data(); }

  Backend& backend_;

 private:
  Algo algo_;
  int replicas_ = 0;
  std::int64_t iteration_ = 0;
  std::string graph_key_;
  DeviceArray<std::int64_t> counters_;
  DeviceArray<float> metrics_;
  std::vector<const Network*> networks_;
};

// Forward of one network (params on the backend) over host observations; returns
// rows x output_dim values on the host.
std::vector<float> evaluate_mlp(Backend& backend, const MlpLayout& layout, const float* params,
                                const std::vector<float>& obs, int rows);

}  // namespace gladius
