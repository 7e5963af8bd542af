// One run of `gladius train`, callable from the driver and from the Python package
// (docs/DESIGN.md sections 13 and 14): the options as the flags give them, the hooks a caller
// may add, and the run itself. The driver's subcommand is add_train_options + check_train_options
// + run_train with the default hooks; the Python module builds the same options from keyword
// arguments through the same CLI11 flags, so both take every setting through one parser.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <iostream>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "gladius/trainer_config.hpp"
#include "gladius/training_metrics.hpp"

namespace gladius::cli {

// What the flags of `gladius train` set.
struct TrainOptions {
  std::string dataset, out, config, backend = "cpu", hidden, lr_q, lr_xi, lambda;
  std::string metrics_format = "csv", schedule, preset = "paper";
  std::string debias_weight, huber, abs_residual, grad_clip, weight_decay, lr_decay, init_bias;
  std::string average_q, support_filter, debias_cap;
  std::string env, eval_policy = "greedy", algo = "off-gladius";
  // Whether evaluations run on a host thread beside the training: auto (on with CUDA), on, off.
  // The numbers are the same either way, so a resume may change it.
  std::string eval_overlap = "auto";
  std::optional<float> cql_alpha, optidice_alpha;
  std::optional<std::int64_t> target_update_every;
  std::int64_t eval_every = 1000;
  int eval_episodes = 10;
  std::uint64_t eval_seed = 0;
  std::optional<std::int64_t> iterations, log_every, average_window, mc_warm_start;
  std::optional<int> xi_steps, batch, seeds, layer_norm, ensemble;
  std::optional<float> gamma, schedule_c2;
  std::optional<std::uint64_t> seed;
  bool force = false;
  // The run's life: checkpoints (checkpoint_every unset: default_checkpoint_every) and --resume.
  std::optional<std::int64_t> checkpoint_every;
  double checkpoint_minutes = 10;
  int keep_checkpoints = 3;
  std::string resume;
};

// One replica's evaluation at a log point: the mean and (population) std of its returns.
struct EvalResult {
  double mean = 0;
  double std = 0;
};
using EvalRow = std::vector<std::optional<EvalResult>>;  // per replica

// What one log point wrote to the metrics file, for a caller that wants the numbers too.
struct LoggedInterval {
  const TrainingMetrics& metrics;
  const std::optional<ProbeDiagnostics>& probe;  // Off-GLADIUS only
  const EvalRow& eval;                           // per replica; empty entries without --env
  const TrainerConfig& config;
  double it_per_s = 0;
  double elapsed_s = 0;
};

// What a caller adds to a run. The defaults are the driver's.
struct TrainHooks {
  // Where the run's progress lines go.
  std::ostream* out = &std::cout;
  // Runs after each metrics row is written (and checked for divergence).
  std::function<void(const LoggedInterval&)> on_log;
  // Asked at the end of every chunk; true stops the run as SIGINT does: a checkpoint is
  // written, then StoppedBySignal(SIGINT) is thrown (the caller says why in its own terms).
  std::function<bool()> stop_requested;
  // Whether SIGINT and SIGTERM stop the run gracefully (StopSignalScope). An embedding process
  // with signal handlers of its own (Python's) turns this off and asks through stop_requested.
  bool handle_stop_signals = true;
  // With stop_requested set, chunks also end every poll_every iterations (0: only at log,
  // evaluation and checkpoint points), so that a stop is seen within that many iterations. A
  // chunk boundary never changes what is trained (DESIGN.md section 13).
  std::int64_t poll_every = 0;
};

// Adds the flags of `gladius train` to `cmd`, writing into `o` (which must outlive parsing).
void add_train_options(CLI::App& cmd, TrainOptions& o);
// After parsing: --resume alone, or --dataset and --out. Throws std::invalid_argument.
void check_train_options(const CLI::App& cmd, const TrainOptions& o);
// The run: settings, folder, training to the end with metrics and checkpoints. Throws
// StoppedBySignal (host/cli/stop_signal.hpp) when stopped, std::exception on any error.
void run_train(const TrainOptions& o, const TrainHooks& hooks = {});

}  // namespace gladius::cli
