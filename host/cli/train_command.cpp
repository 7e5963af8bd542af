// gladius train: Off-GLADIUS (or, with --algo cql / optidice, a baseline) on a Minari dataset;
// metrics to DIR/metrics.{csv,jsonl}, the run's settings to DIR/run.json, the trained networks
// to DIR/checkpoint-<iteration>.gckpt.
//
// Settings are layered: library defaults, then the paper's per-environment defaults when the
// dataset names CartPole-v1, Acrobot-v1 or LunarLander-v3, then --config FILE.toml, then flags.
// List-valued flags (--lr-q, --lr-xi, --lambda) and --seeds N make a grid of replicas that
// train together. With --env, every replica's current Q is evaluated in that environment every
// --eval-every iterations (the metrics' eval_return / eval_std columns).
//
// --algo cql trains discrete CQL on the same networks, sampler, optimizer, replicas and logs:
// its per-environment defaults replace Off-GLADIUS's (gladius/cql_trainer.hpp), --lr-q is its
// learning rate, descent_loss logs the CQL loss, ascent_loss its conservative term, and the
// checkpoint's Q network is what `gladius q` and `gladius eval` read.
// --algo optidice trains OptiDICE likewise: --lr-q is the nu and policy learning rate, --lr-xi
// the w network's; descent_loss logs the nu loss, ascent_loss the w-network loss, mean_q the
// mean nu(s); the checkpoint's "Q" network is the policy, so greedy evaluation takes the argmax
// of its logits and softmax evaluation (lambda 1) samples the policy itself.
//
// The run's life (DESIGN.md section 13): DIR is locked while the run holds it; checkpoints are
// written every --checkpoint-every iterations and --checkpoint-minutes of wall time, the last
// --keep-checkpoints kept; SIGINT or SIGTERM stops at the end of the current chunk with a
// checkpoint; --resume DIR continues from DIR's latest checkpoint, bit for bit.
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include "gladius/backend.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/dataset.hpp"
#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/off_gladius_presets.hpp"
#include "gladius/trainer.hpp"
#include "gladius/version.hpp"
#include "host/cli/checkpoint_schedule.hpp"
#include "host/cli/cli_parsing.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/divergence_check.hpp"
#include "host/cli/invocation.hpp"
#include "host/cli/metrics_resume.hpp"
#include "host/cli/number_options.hpp"
#include "host/cli/replica_evaluation.hpp"
#include "host/cli/run_checkpoint.hpp"
#include "host/cli/run_folder.hpp"
#include "host/cli/run_record.hpp"
#include "host/cli/stop_signal.hpp"
#include "host/cli/train_run.hpp"
#include "host/cli/training_loop.hpp"
#include "host/core/algorithm_registry.hpp"
#include "host/core/atomic_file.hpp"
#include "host/core/json_fields.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

// The stabiliser flags, each a comma-separated list that joins the replica grid.
struct StabiliserLists {
  std::vector<float> debias_weight, huber, abs_residual, grad_clip, weight_decay, lr_decay;
  std::vector<float> average_q, support_filter, debias_cap;
  std::vector<std::optional<float>> init_bias;  // nullopt: "auto", from the dataset
  bool any = false;
};

StabiliserLists parse_stabilisers(const TrainOptions& o, const ReplicaConfig& base) {
  StabiliserLists l;
  auto list = [&](const std::string& text, const char* flag, float fallback) {
    if (text.empty()) return std::vector<float>{fallback};
    l.any = true;
    return parse_nonnegative_list(text, flag);
  };
  l.debias_weight = list(o.debias_weight, "--debias-weight", base.debias_weight);
  l.huber = list(o.huber, "--huber", base.huber);
  auto switches = [&](const std::string& text, const char* flag, bool fallback) {
    std::vector<float> values = list(text, flag, fallback ? 1.0f : 0.0f);
    for (float v : values) {
      if (v != 0 && v != 1) {
        throw std::invalid_argument(std::string(flag) + " '" + text +
                                    "' is invalid: expected 0 (off) or 1 (on), comma-separated");
      }
    }
    return values;
  };
  l.abs_residual = switches(o.abs_residual, "--abs-residual", base.abs_residual);
  l.debias_cap = list(o.debias_cap, "--debias-cap", base.debias_cap);
  l.average_q = switches(o.average_q, "--average-q", base.average_q);
  l.grad_clip = list(o.grad_clip, "--grad-clip", base.grad_clip);
  l.weight_decay = list(o.weight_decay, "--weight-decay", base.weight_decay);
  l.lr_decay = list(o.lr_decay, "--lr-decay", base.lr_decay);
  l.support_filter = list(o.support_filter, "--support-filter", base.support_filter);
  if (o.init_bias.empty()) {
    l.init_bias = {base.init_bias_from_data ? std::nullopt : std::optional<float>(base.init_bias)};
  } else {
    l.any = true;
    l.init_bias = parse_number_or_auto_list(o.init_bias, "--init-bias");
  }
  return l;
}

// The run's settings, in layers: the algorithm's defaults for the environment, the preset,
// --config, the flags, the replica grid, then the algorithm's own flags. The middle layers work
// on one OffGladiusConfig, because the config file and the flags hold Off-GLADIUS's keys beside
// the shared ones; a baseline then takes its shared part.
AlgoConfig build_config(const TrainOptions& o, Algo algo, const MinariMetadata& meta,
                        std::ostream& log) {
  AlgoConfig config = default_algo_config(algo, meta.env_id);
  OffGladiusConfig c =
      std::get<OffGladiusConfig>(default_algo_config(Algo::kOffGladius, meta.env_id));
  static_cast<TrainerConfig&>(c) = common_config(config);
  const OffGladiusPreset preset = parse_off_gladius_preset(o.preset);
  if (preset != OffGladiusPreset::kPaper) {
    if (algo != Algo::kOffGladius) {
      throw std::invalid_argument("--preset " + o.preset +
                                  " is an Off-GLADIUS setting; it needs "
                                  "--algo off-gladius");
    }
    apply_off_gladius_preset(preset, c, meta.env_id);
    log << "using the " << o.preset << " preset\n";
  }
  if (is_paper_env(meta.env_id)) {
    if (algo == Algo::kOffGladius) {
      log << "using the paper's " << meta.env_id << " defaults (Appendix B.2)\n";
    } else {
      log << "using the " << algo_title(algo) << " defaults for " << meta.env_id << "\n";
    }
  }
  if (!o.config.empty()) c = load_config_toml(o.config, c);
  if (o.gamma) c.gamma = *o.gamma;
  if (o.batch) c.batch = *o.batch;
  if (o.xi_steps) c.xi_steps = *o.xi_steps;
  if (o.iterations) c.iterations = *o.iterations;
  if (o.log_every) c.log_every = *o.log_every;
  if (!o.hidden.empty()) c.hidden = parse_hidden(o.hidden, "--hidden");
  if (o.layer_norm) {
    if (*o.layer_norm != 0 && *o.layer_norm != 1)
      throw std::invalid_argument("--layer-norm is " + std::to_string(*o.layer_norm) +
                                  "; it takes 0 (off) or 1 (on)");
    if (*o.layer_norm == 1 && algo != Algo::kOffGladius) {
      throw std::invalid_argument(
          "--layer-norm is an Off-GLADIUS option; it needs --algo off-gladius");
    }
    c.layer_norm = *o.layer_norm == 1;
  }
  if (o.schedule_c2) c.schedule_c2 = *o.schedule_c2;
  if (o.average_window) {
    if (algo != Algo::kOffGladius) {
      throw std::invalid_argument(
          "--average-window is an Off-GLADIUS option; it needs --algo off-gladius");
    }
    c.average_window = *o.average_window;
  }
  if (o.mc_warm_start) {
    if (algo != Algo::kOffGladius) {
      throw std::invalid_argument(
          "--mc-warm-start is an Off-GLADIUS option; it needs --algo off-gladius");
    }
    c.mc_warm_start = *o.mc_warm_start;
  }
  if (o.schedule == "constant") c.schedule = StepSchedule::kConstant;
  if (o.schedule == "inverse_time") c.schedule = StepSchedule::kInverseTime;

  // The replica grid: every combination of seeds x lr_q x lr_xi x lambda x the stabilisers.
  const ReplicaConfig base = c.replicas.front();
  const StabiliserLists stab = parse_stabilisers(o, base);
  if (stab.any && algo != Algo::kOffGladius) {
    throw std::invalid_argument(
        "--debias-weight, --huber, --abs-residual, --debias-cap, --grad-clip, --weight-decay, "
        "--lr-decay, --init-bias and --average-q are Off-GLADIUS options; they need --algo "
        "off-gladius");
  }
  // --ensemble K makes each run of the grid K replicas that differ in their seed only, unless
  // the config file lists the replicas itself (then they are grouped as listed).
  if (o.ensemble) {
    if (*o.ensemble < 1 || *o.ensemble > TrainerConfig::kMaxEnsemble) {
      throw std::invalid_argument("--ensemble " + std::to_string(*o.ensemble) +
                                  " is invalid: expected a member count in [1, " +
                                  std::to_string(TrainerConfig::kMaxEnsemble) + "]");
    }
    c.ensemble = *o.ensemble;
  }
  const bool grid = !o.lr_q.empty() || !o.lr_xi.empty() || !o.lambda.empty() || o.seeds || o.seed ||
                    stab.any || (o.ensemble && c.replicas.size() == 1);
  if (grid) {
    const auto lr_q =
        o.lr_q.empty() ? std::vector<float>{base.lr_q} : parse_positive_list(o.lr_q, "--lr-q");
    const auto lr_xi =
        o.lr_xi.empty() ? std::vector<float>{base.lr_xi} : parse_positive_list(o.lr_xi, "--lr-xi");
    const auto lambda = o.lambda.empty() ? std::vector<float>{base.lambda}
                                         : parse_positive_list(o.lambda, "--lambda");
    const std::uint64_t first_seed = o.seed.value_or(base.seed);
    if (o.seeds.value_or(1) < 1) throw std::invalid_argument("--seeds must be at least 1");
    // An ensemble's members take consecutive seeds: run g's are first + g K .. first + g K + K - 1.
    const std::uint64_t seeds =
        static_cast<std::uint64_t>(o.seeds.value_or(1)) * static_cast<std::uint64_t>(c.ensemble);
    if (seeds > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
      throw std::invalid_argument(
          "--seeds " + std::to_string(o.seeds.value_or(1)) + " with --ensemble " +
          std::to_string(c.ensemble) + " asks for more than " +
          std::to_string(std::numeric_limits<int>::max()) + " seeds per configuration");
    }
    if (first_seed > std::numeric_limits<std::uint64_t>::max() - (seeds - 1)) {
      throw std::invalid_argument(
          "--seed " + std::to_string(first_seed) + " with --seeds " +
          std::to_string(o.seeds.value_or(1)) +
          (c.ensemble > 1 ? " and --ensemble " + std::to_string(c.ensemble) : std::string()) +
          " runs past the largest seed, " +
          std::to_string(std::numeric_limits<std::uint64_t>::max()));
    }
    // Each list multiplies the grid; the first expanded varies slowest, the seed fastest.
    std::vector<ReplicaConfig> replicas = {base};
    auto expand = [&replicas](const auto& values, auto set) {
      std::vector<ReplicaConfig> next;
      for (const ReplicaConfig& r : replicas) {
        for (const auto& v : values) {
          ReplicaConfig x = r;
          set(x, v);
          next.push_back(x);
        }
      }
      replicas = std::move(next);
    };
    expand(lr_q, [](ReplicaConfig& r, float v) { r.lr_q = v; });
    expand(lr_xi, [](ReplicaConfig& r, float v) { r.lr_xi = v; });
    expand(lambda, [](ReplicaConfig& r, float v) { r.lambda = v; });
    expand(stab.debias_weight, [](ReplicaConfig& r, float v) { r.debias_weight = v; });
    expand(stab.huber, [](ReplicaConfig& r, float v) { r.huber = v; });
    expand(stab.abs_residual, [](ReplicaConfig& r, float v) { r.abs_residual = v != 0; });
    expand(stab.debias_cap, [](ReplicaConfig& r, float v) { r.debias_cap = v; });
    expand(stab.grad_clip, [](ReplicaConfig& r, float v) { r.grad_clip = v; });
    expand(stab.weight_decay, [](ReplicaConfig& r, float v) { r.weight_decay = v; });
    expand(stab.lr_decay, [](ReplicaConfig& r, float v) { r.lr_decay = v; });
    expand(stab.average_q, [](ReplicaConfig& r, float v) { r.average_q = v != 0; });
    expand(stab.support_filter, [](ReplicaConfig& r, float v) { r.support_filter = v; });
    expand(stab.init_bias, [](ReplicaConfig& r, const std::optional<float>& v) {
      r.init_bias_from_data = !v.has_value();
      r.init_bias = v.value_or(0.0f);
    });
    std::vector<std::uint64_t> seed_list;
    for (std::uint64_t s = 0; s < seeds; ++s) seed_list.push_back(first_seed + s);
    expand(seed_list, [](ReplicaConfig& r, std::uint64_t v) { r.seed = v; });
    c.replicas = std::move(replicas);
  }
  c.validate();
  if (auto* gladius = std::get_if<OffGladiusConfig>(&config)) {
    *gladius = c;
  } else {
    common_config(config) = c;
  }
  if (auto* cql = std::get_if<CqlConfig>(&config)) {
    if (o.cql_alpha) cql->alpha = *o.cql_alpha;
    if (o.target_update_every) cql->target_update_every = *o.target_update_every;
  }
  if (auto* optidice = std::get_if<OptiDiceConfig>(&config)) {
    if (o.optidice_alpha) optidice->alpha = *o.optidice_alpha;
  }
  validate(config);
  return config;
}

// Takes the run folder: its lock, then no temporaries of a killed write, then no earlier run
// (refused, or removed with --force) unless this run resumes it.
std::unique_ptr<RunFolderLock> prepare_out_dir(const fs::path& out, bool force, bool resume,
                                               std::ostream& log) {
  auto lock = std::make_unique<RunFolderLock>(out, resume ? "--resume" : "--out");
  remove_stale_temporaries(out);
  if (!resume && holds_train_run(out)) {
    if (!force) {
      throw std::runtime_error("--out " + out.string() +
                               " already holds a run; choose another folder, pass --force to "
                               "replace it, or --resume " +
                               out.string() + " to continue it");
    }
    const std::size_t removed = remove_train_outputs(out);
    log << "--force: removed the " << removed << " files of the earlier run in " << out.string()
        << "\n";
  }
  return lock;
}

std::string init_bias_text(const ReplicaConfig& r) {
  if (r.init_bias_from_data) return "auto";
  std::ostringstream out;
  out << r.init_bias;
  return out.str();
}

class MetricsLog {
 public:
  // `num_actions` columns greedy_a<k> carry the probe's greedy-action shares. `append`: a
  // resumed run continues the file (truncate_metrics_after has cut it back to its checkpoint).
  MetricsLog(const fs::path& file, bool jsonl, int num_actions, bool append)
      : file_(file),
        jsonl_(jsonl),
        num_actions_(num_actions),
        out_(file, append ? std::ios::app : std::ios::trunc) {
    if (!out_) {
      throw std::runtime_error(file.string() + ": cannot open for writing (" +
                               std::strerror(errno) + ")");
    }
    if (!jsonl_ && !append) out_ << csv_header(num_actions_);
    check_written();
  }
  static std::string csv_header(int num_actions) {
    std::string header =
        "iteration,replica,seed,lr_q,lr_xi,lambda,descent_loss,ascent_loss,mean_q,"
        "debias_weight,huber,abs_residual,debias_cap,grad_clip,weight_decay,lr_decay,init_bias,"
        "average_q,support_filter,td_term,debias_term,negative_rows,max_abs_q,q_grad_norm,"
        "xi_grad_norm,";
    for (int a = 0; a < num_actions; ++a) header += "greedy_a" + std::to_string(a) + ',';
    return header + "behavior_loss,it_per_s,elapsed_s,eval_return,eval_std\n";
  }
  // `probe` is set for Off-GLADIUS only; the baselines leave its columns and the loss
  // diagnostics empty.
  void write(const TrainingMetrics& m, const TrainerConfig& c, double it_per_s, double elapsed,
             const EvalRow& eval, const std::optional<ProbeDiagnostics>& probe) {
    for (std::size_t r = 0; r < c.replicas.size(); ++r) {
      const ReplicaConfig& rc = c.replicas[r];
      const std::optional<EvalResult>& e = eval.at(r);
      if (jsonl_) {
        nlohmann::json line = {{"iteration", m.iteration},
                               {"replica", r},
                               {"seed", rc.seed},
                               {"lr_q", rc.lr_q},
                               {"lr_xi", rc.lr_xi},
                               {"lambda", rc.lambda},
                               {"descent_loss", m.descent_loss[r]},
                               {"ascent_loss", m.ascent_loss[r]},
                               {"mean_q", m.mean_q[r]},
                               {"debias_weight", rc.debias_weight},
                               {"huber", rc.huber},
                               {"abs_residual", rc.abs_residual},
                               {"debias_cap", rc.debias_cap},
                               {"grad_clip", rc.grad_clip},
                               {"weight_decay", rc.weight_decay},
                               {"lr_decay", rc.lr_decay},
                               {"init_bias", init_bias_text(rc)},
                               {"average_q", rc.average_q},
                               {"support_filter", rc.support_filter},
                               {"it_per_s", it_per_s},
                               {"elapsed_s", elapsed},
                               {"eval_return", e ? nlohmann::json(e->mean) : nlohmann::json()},
                               {"eval_std", e ? nlohmann::json(e->std) : nlohmann::json()}};
        if (probe) {
          line["td_term"] = m.td_term[r];
          line["debias_term"] = m.debias_term[r];
          line["negative_rows"] = m.negative_rows[r];
          line["max_abs_q"] = m.max_abs_q[r];
          line["q_grad_norm"] = probe->q_grad_norm[r];
          line["xi_grad_norm"] = probe->xi_grad_norm[r];
          line["greedy_share"] = probe->greedy_share[r];
          if (!probe->behavior_loss.empty()) line["behavior_loss"] = probe->behavior_loss[r];
        }
        out_ << line.dump() << "\n";
      } else {
        out_ << m.iteration << ',' << r << ',' << rc.seed << ',' << rc.lr_q << ',' << rc.lr_xi
             << ',' << rc.lambda << ',' << m.descent_loss[r] << ',' << m.ascent_loss[r] << ','
             << m.mean_q[r] << ',' << rc.debias_weight << ',' << rc.huber << ','
             << (rc.abs_residual ? 1 : 0) << ',' << rc.debias_cap << ',' << rc.grad_clip << ','
             << rc.weight_decay << ',' << rc.lr_decay << ',' << init_bias_text(rc) << ','
             << (rc.average_q ? 1 : 0) << ',' << rc.support_filter << ',';
        if (probe) {
          out_ << m.td_term[r] << ',' << m.debias_term[r] << ',' << m.negative_rows[r] << ','
               << m.max_abs_q[r] << ',' << probe->q_grad_norm[r] << ',' << probe->xi_grad_norm[r]
               << ',';
          for (double share : probe->greedy_share[r]) out_ << share << ',';
          if (!probe->behavior_loss.empty()) out_ << probe->behavior_loss[r];
          out_ << ',';
        } else {
          out_ << std::string(7 + static_cast<std::size_t>(num_actions_), ',');
        }
        out_ << it_per_s << ',' << elapsed << ',';
        if (e) {
          out_ << e->mean << ',' << e->std;
        } else {
          out_ << ',';  // no evaluation on this row: both fields empty
        }
        out_ << '\n';
      }
    }
    check_written();
  }

 private:
  // A full disk or a lost file system stops the run: metrics that silently end mid-line would
  // pass for a finished run (DESIGN.md section 13).
  void check_written() {
    errno = 0;
    out_.flush();
    if (!out_) {
      const int error = errno;
      throw std::runtime_error(file_.string() + ": write failed (" +
                               (error != 0 ? std::strerror(error) : "stream error") + ")");
    }
  }

  fs::path file_;
  bool jsonl_;
  int num_actions_;
  std::ofstream out_;
};

// A fixed set of dataset observations (the same in every run of the dataset) on which the
// greedy-action shares are read.
std::vector<float> probe_states(const Dataset& data, int rows) {
  std::vector<float> obs;
  obs.reserve(static_cast<std::size_t>(rows) * data.obs_dim);
  std::mt19937_64 rng(0x70726f6265ull);
  std::uniform_int_distribution<std::size_t> pick(0, data.size() - 1);
  for (int i = 0; i < rows; ++i) {
    const std::size_t row = pick(rng);
    const float* s = data.obs.data() + row * data.obs_dim;
    obs.insert(obs.end(), s, s + data.obs_dim);
  }
  return obs;
}

// The environment the policies are evaluated in: it must fit the dataset's observations and
// actions, which is what the Q networks are built for.
void check_eval_env(const TrainOptions& o, const Dataset& data, const MinariMetadata& meta,
                    std::ostream& log) {
  const std::unique_ptr<Env> env = make_env(o.env);
  if (env->observation_dim() != data.obs_dim || env->num_actions() != data.num_actions) {
    throw std::invalid_argument(
        "--env " + o.env + " has obs dim " + std::to_string(env->observation_dim()) + " and " +
        std::to_string(env->num_actions()) + " actions, but the dataset " + o.dataset +
        " has obs dim " + std::to_string(data.obs_dim) + " and " +
        std::to_string(data.num_actions) + " actions" +
        (meta.env_id.empty() ? "" : " (it was collected in " + meta.env_id + ")"));
  }
  if (!meta.env_id.empty() && meta.env_id != o.env) {
    log << "note: evaluating in " << o.env << " though the dataset names " << meta.env_id << "\n";
  }
  if (o.eval_every < 1) throw std::invalid_argument("--eval-every must be at least 1");
  if (o.eval_episodes < 1) throw std::invalid_argument("--eval-episodes must be at least 1");
  parse_q_policy_kind(o.eval_policy);
}

// Per replica: an ensemble's result on its first member's row (summaries_by_replica).
EvalRow eval_row(const std::vector<EvaluationSummary>& per_policy, int members) {
  EvalRow row;
  for (const std::optional<EvaluationSummary>& s : cli::summaries_by_replica(per_policy, members)) {
    row.push_back(s ? std::optional<EvalResult>(EvalResult{s->mean, s->std}) : std::nullopt);
  }
  return row;
}

// A metrics row whose evaluation may still be running: the numbers of its log point, and its
// evaluation, either done or running beside the training (DESIGN.md section 13).
struct LogPointRow {
  TrainingMetrics metrics;
  std::optional<ProbeDiagnostics> probe;
  double it_per_s = 0;
  double elapsed_s = 0;
  std::int64_t first_iteration = 0;  // the first iteration the row's means cover
  EvalRow eval;
  std::future<std::vector<EvaluationSummary>> running;  // valid while the evaluation runs
};

// Where a run starts: a fresh one at iteration 0, a resumed one at its checkpoint.
struct RunStart {
  std::optional<Checkpoint> checkpoint;  // set on --resume
  std::filesystem::path checkpoint_file;
  double elapsed_s = 0;  // the elapsed_s the interrupted run had reached
};

// Trains to the config's iterations in chunks that end at every log, evaluation and checkpoint
// point (the one training loop, DESIGN.md section 2.3): a log point (and the last iteration)
// reads and logs the metrics, an evaluation point evaluates with --env as well, and a
// checkpoint is written on the schedule, on a stop signal and at the end (section 13). A
// checkpoint between log points keeps the metric sums not read yet, so the next logged row is
// the one an uninterrupted run writes.
void train_and_log(const TrainOptions& o, Backend& backend, Trainer& trainer, const fs::path& out,
                   const Dataset& data, const RunStart& run_start, const TrainHooks& hooks) {
  std::ostream& log_out = *hooks.out;
  const TrainerConfig& config = trainer.common_config();
  const bool evaluate = !o.env.empty();
  const std::string hint(divergence_hint(trainer.algo()));
  MetricsLog log(out / ("metrics." + o.metrics_format), o.metrics_format == "jsonl",
                 data.num_actions, run_start.checkpoint.has_value());
  const CheckpointPolicy policy{
      o.checkpoint_every.value_or(default_checkpoint_every(config.iterations, config.log_every)),
      o.checkpoint_minutes * 60.0, o.keep_checkpoints};
  const CheckpointSchedule schedule(policy);
  constexpr int kProbeRows = 512;
  const std::vector<float> probe_obs = probe_states(data, kProbeRows);
  const auto start = std::chrono::steady_clock::now();
  auto last = start;  // the end of the last stop's work: what follows is training
  auto last_checkpoint = start;
  // it/s of a logged row: the iterations since the previous row over the time spent training
  // them, without the checkpoints, evaluations and probes between.
  std::int64_t logged_iteration = trainer.iteration();
  double training_seconds = 0;
  std::vector<std::int64_t> stops = {config.log_every, policy.every};
  if (evaluate) stops.push_back(o.eval_every);
  if (hooks.stop_requested && hooks.poll_every > 0) stops.push_back(hooks.poll_every);
  // With --eval-overlap (by default on CUDA) an evaluation runs on a host thread beside the
  // training that follows it, and its row is written at the next log point, checkpoint or stop
  // (DESIGN.md section 13). On the CPU backend it would take cores from the training: by
  // default it runs in place.
  const bool evaluate_beside = cli::evaluates_beside(o.eval_overlap, backend);
  const QPolicyKind eval_kind =
      evaluate ? parse_q_policy_kind(o.eval_policy) : QPolicyKind::kGreedy;
  std::optional<LogPointRow> pending;
  // Writes, prints and checks one row, waiting for its evaluation if that still runs.
  auto emit = [&](LogPointRow& row) {
    if (row.running.valid()) row.eval = eval_row(row.running.get(), config.ensemble);
    const TrainingMetrics& m = row.metrics;
    const EvalRow& eval = row.eval;
    try {
      log.write(m, config, row.it_per_s, row.elapsed_s, eval, row.probe);
    } catch (const std::runtime_error& e) {
      // The run stops: the folder keeps its last checkpoint, from which it can continue.
      throw std::runtime_error(std::string(e.what()) + " at iteration " +
                               std::to_string(m.iteration) + "; " + last_checkpoint_text(out, "") +
                               (list_checkpoints(out).empty()
                                    ? ""
                                    : "; once the disk has room, continue with gladius train "
                                      "--resume " +
                                          out.string()));
    }
    log_out << "iteration " << m.iteration << "  descent " << m.descent_loss[0] << "  ascent "
            << m.ascent_loss[0] << "  mean_q " << m.mean_q[0] << "  " << row.it_per_s << " it/s";
    if (eval[0]) {
      log_out << "  eval_return " << eval[0]->mean << " +- " << eval[0]->std << " ("
              << o.eval_policy;
      if (config.ensemble > 1) {
        log_out << " on the mean Q of replicas 0-" << config.ensemble - 1;
      }
      // The evaluation acts through the behaviour filter where the replica has one.
      if (const float tau = config.replicas[0].support_filter; tau > 0) {
        log_out << " within the behaviour filter " << tau;
      }
      log_out << ", " << o.eval_episodes << " episodes)";
    }
    // Flushed at once: a run's log is most often a file followed with tail -f (nohup,
    // a batch job), where a buffered stream shows nothing for many log intervals.
    log_out << "\n" << std::flush;
    if (const std::optional<std::string> bad = non_finite_metric(m, row.probe.has_value())) {
      throw std::runtime_error("training diverged " +
                               (row.first_iteration == m.iteration
                                    ? "at iteration " + std::to_string(m.iteration)
                                    : "in iterations " + std::to_string(row.first_iteration) +
                                          " to " + std::to_string(m.iteration)) +
                               ": " + *bad + " (non-finite); " +
                               last_checkpoint_text(out, "good ") + "; " + hint);
    }
    if (hooks.on_log) {
      hooks.on_log(LoggedInterval{m, row.probe, eval, config, row.it_per_s, row.elapsed_s});
    }
  };
  auto emit_pending = [&] {
    if (!pending) return;
    LogPointRow row = std::move(*pending);
    pending.reset();
    emit(row);
  };
  run_training_loop(trainer, config.iterations, stops, [&](std::int64_t chunk) {
    const std::int64_t iteration = trainer.iteration();
    const std::int64_t previous = iteration - chunk;
    const bool done = iteration >= config.iterations;
    const bool eval_point = evaluate && iteration % o.eval_every == 0;
    const bool log_point = done || eval_point || iteration % config.log_every == 0;
    if (log_point) {
      LogPointRow row;
      row.metrics = trainer.read_metrics();  // waits for the device
      const auto now = std::chrono::steady_clock::now();
      training_seconds += std::chrono::duration<double>(now - last).count();
      row.elapsed_s = run_start.elapsed_s + std::chrono::duration<double>(now - start).count();
      const std::int64_t logged = iteration - logged_iteration;
      row.it_per_s = training_seconds > 0 ? static_cast<double>(logged) / training_seconds : 0.0;
      row.first_iteration = logged_iteration + 1;
      row.eval.resize(config.replicas.size());
      emit_pending();  // the previous row first: the file stays in iteration order
      row.probe = trainer.probe(probe_obs, kProbeRows);
      if (eval_point) {
        // Taken now, so the evaluation sees this iteration's networks however far the
        // training has gone when it runs.
        cli::PolicySnapshot snapshot = cli::snapshot_policies(backend, trainer);
        if (evaluate_beside && !done && !non_finite_metric(row.metrics, row.probe.has_value())) {
          row.running = cli::start_evaluation(std::move(snapshot), o.env, eval_kind,
                                              o.eval_episodes, o.eval_seed);
        } else {
          row.eval = eval_row(
              cli::evaluate_snapshot(snapshot, o.env, eval_kind, o.eval_episodes, o.eval_seed),
              config.ensemble);
        }
      }
      if (row.running.valid()) {
        pending = std::move(row);
      } else {
        emit(row);
      }
      logged_iteration = iteration;
      training_seconds = 0;
    } else {
      backend.synchronize();  // the chunk's time, not the checkpoint's wait for the device
      training_seconds +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - last).count();
    }
    int stop_signal = hooks.handle_stop_signals ? StopSignalScope::requested() : 0;
    if (stop_signal == 0 && hooks.stop_requested && hooks.stop_requested()) stop_signal = SIGINT;
    const double since_checkpoint =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint).count();
    if (!done && (stop_signal != 0 || schedule.due(previous, iteration, since_checkpoint))) {
      // The metrics file holds every row up to a checkpoint, which a resume keeps.
      emit_pending();
      const fs::path file = write_checkpoint(trainer, out, policy.keep);
      last_checkpoint = std::chrono::steady_clock::now();
      log_out << "wrote " << file.string() << "\n";
    }
    if (!done && stop_signal != 0) {
      throw StoppedBySignal(
          stop_signal, std::string("stopped by ") + strsignal(stop_signal) + " at iteration " +
                           std::to_string(iteration) + " of " + std::to_string(config.iterations) +
                           "; continue with: gladius train --resume " + out.string());
    }
    last = std::chrono::steady_clock::now();
  });
  emit_pending();
  const fs::path file = write_checkpoint(trainer, out, policy.keep);
  log_out << "wrote " << file.string() << "\n";
}

// What run.json records for --resume (host/cli/run_record.hpp), and back.
RunOptions recorded_options(const TrainOptions& o) {
  RunOptions r;
  r.algo = o.algo;
  r.dataset = fs::absolute(o.dataset).string();
  r.backend = o.backend;
  r.metrics_format = o.metrics_format;
  r.env = o.env;
  r.eval_every = o.eval_every;
  r.eval_episodes = o.eval_episodes;
  r.eval_policy = o.eval_policy;
  r.eval_seed = o.eval_seed;
  r.checkpoint_every = o.checkpoint_every.value_or(0);
  r.checkpoint_minutes = o.checkpoint_minutes;
  r.keep_checkpoints = o.keep_checkpoints;
  return r;
}

TrainOptions options_of_run(const RunOptions& r, const std::string& dir) {
  TrainOptions o;
  o.algo = r.algo;
  o.dataset = r.dataset;
  o.backend = r.backend;
  o.metrics_format = r.metrics_format;
  o.env = r.env;
  o.eval_every = r.eval_every;
  o.eval_episodes = r.eval_episodes;
  o.eval_policy = r.eval_policy;
  o.eval_seed = r.eval_seed;
  o.checkpoint_every = r.checkpoint_every;
  o.checkpoint_minutes = r.checkpoint_minutes;
  o.keep_checkpoints = r.keep_checkpoints;
  o.out = dir;
  o.resume = dir;
  return o;
}

void check_lifecycle_options(const TrainOptions& o) {
  if (o.checkpoint_every && *o.checkpoint_every < 1) {
    throw std::invalid_argument("--checkpoint-every must be at least 1 (iterations)");
  }
  if (!(o.checkpoint_minutes > 0) || !std::isfinite(o.checkpoint_minutes)) {
    throw std::invalid_argument("--checkpoint-minutes must be a positive number of minutes");
  }
  if (o.keep_checkpoints < 0) {
    throw std::invalid_argument("--keep-checkpoints must be 0 (keep all) or more");
  }
}

// The settings of the run that --resume continues: run.json's, which its latest checkpoint must
// hold too, on the dataset it trained on, not yet complete.
// With extend_to (--resume DIR --iters N) the run goes on to iteration N instead of the recorded
// count: how long a run trains is no part of how it trains (no schedule reads the total), so
// the checkpoints are compared with run.json with their iteration counts aside.
AlgoConfig resumed_config(const TrainOptions& o, const nlohmann::json& record,
                          const RunStart& run_start, const Dataset& data,
                          std::optional<std::int64_t> extend_to) {
  const Checkpoint& checkpoint = *run_start.checkpoint;
  const std::string what = "--resume " + o.resume + ": ";
  AlgoConfig config;
  try {
    const auto settings = record.find("algo_settings");
    config = algo_config_from_json(parse_algo(o.algo), record.at("config"),
                                   settings == record.end() ? nullptr : &*settings);
    validate(config);
  } catch (const std::exception& e) {
    throw std::runtime_error(what + (fs::path(o.resume) / "run.json").string() + ": " + e.what() +
                             "; the run cannot be resumed");
  }
  AlgoConfigJson recorded = algo_config_to_json(config);
  AlgoConfigJson saved = algo_config_to_json(checkpoint.config);
  recorded.config.erase("iterations");
  saved.config.erase("iterations");
  if (checkpoint.algo() != algo_of(config) || saved.config != recorded.config ||
      saved.settings != recorded.settings) {
    throw std::runtime_error(what + "its latest checkpoint " + run_start.checkpoint_file.string() +
                             " holds other settings than run.json");
  }
  if (record.value("transitions", std::int64_t{-1}) != static_cast<std::int64_t>(data.size()) ||
      record.value("obs_dim", 0) != data.obs_dim ||
      record.value("num_actions", 0) != data.num_actions) {
    throw std::runtime_error(what + "the dataset " + o.dataset +
                             " is not the one the run trained on (its size or shape differs)");
  }
  if (extend_to) {
    if (*extend_to <= checkpoint.iteration()) {
      throw std::invalid_argument(
          what + "--iters " + std::to_string(*extend_to) + " is not beyond its latest checkpoint " +
          run_start.checkpoint_file.string() + " (iteration " +
          std::to_string(checkpoint.iteration()) + "); give a larger count");
    }
    common_config(config).iterations = *extend_to;
    validate(config);
    return config;
  }
  const std::int64_t iterations = common_config(config).iterations;
  if (checkpoint.iteration() >= iterations) {
    throw std::runtime_error(what + "the run is complete (iteration " +
                             std::to_string(checkpoint.iteration()) + " of " +
                             std::to_string(iterations) +
                             "); nothing to continue (--iters N with --resume trains it on to "
                             "iteration N)");
  }
  return config;
}

// --resume DIR takes every setting from DIR/run.json; a flag beside it would be silently
// ignored or make the resumed run differ from the one it continues. --iters alone may come
// with it: it says how far to go on, which changes nothing about the iterations themselves.
void check_resume_alone(const CLI::App& cmd) {
  for (const CLI::Option* option : cmd.get_options()) {
    const std::string name = option->get_name();
    if (option->count() > 0 && name != "--resume" && name != "--help" && name != "--iters" &&
        name != "--eval-overlap") {
      throw std::invalid_argument(
          "--resume takes every setting from the run's run.json (only "
          "--iters and --eval-overlap may come with it); " +
          name + " cannot be given with it");
    }
  }
}

}  // namespace

void run_train(const TrainOptions& given, const TrainHooks& hooks) {
  std::ostream& log = *hooks.out;
  // --resume DIR: the settings of the run in DIR, its folder held from the start.
  TrainOptions o = given;
  std::unique_ptr<RunFolderLock> lock;
  RunStart run_start;
  nlohmann::json resumed_record;
  const bool resume = !given.resume.empty();
  if (resume) {
    const fs::path dir = given.resume;
    if (!fs::is_directory(dir)) {
      throw std::runtime_error("--resume " + given.resume + ": no such run folder");
    }
    lock = prepare_out_dir(dir, false, true, log);
    RecordedRun recorded = read_run_record(dir);
    o = options_of_run(recorded.options, given.resume);
    o.iterations = given.iterations;
    o.eval_overlap = given.eval_overlap;
    resumed_record = std::move(recorded.record);
    const std::vector<fs::path> checkpoints = list_checkpoints(dir);
    if (checkpoints.empty()) {
      throw std::runtime_error("--resume " + given.resume +
                               ": the run wrote no checkpoint before it stopped, so there is "
                               "nothing to continue; start it again with --force");
    }
    run_start.checkpoint_file = checkpoints.back();
    run_start.checkpoint = load_checkpoint(run_start.checkpoint_file);
  }
  if (o.metrics_format != "csv" && o.metrics_format != "jsonl") {
    throw std::invalid_argument("--metrics-format must be csv or jsonl");
  }
  check_lifecycle_options(o);
  // --dataset is a path or a Minari dataset id; from here on o.dataset is the path it names.
  const std::string dataset_given = o.dataset;
  try {
    o.dataset = resolve_minari_dataset(o.dataset).string();
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(
        std::string(resume ? "--resume " + o.resume + ": the run's dataset " : "--dataset ") +
        e.what());
  }
  MinariMetadata meta;
  const Dataset data = load_minari(o.dataset, &meta);
  for (const std::string& warning : meta.warnings)
    std::cerr << "gladius: warning: " << warning << "\n";
  const bool evaluate = !o.env.empty();
  if (evaluate) {
    check_eval_env(o, data, meta, log);
  } else if (!meta.env_id.empty() && !resume) {
    log << "note: the dataset names " << meta.env_id << "; pass --env " << meta.env_id
        << " to evaluate the policy every --eval-every iterations\n";
  }
  const Algo algo = parse_algo(o.algo);
  if (algo != Algo::kCql && (o.cql_alpha || o.target_update_every)) {
    throw std::invalid_argument("--cql-alpha and --target-update-every need --algo cql");
  }
  if (algo != Algo::kOptiDice && o.optidice_alpha) {
    throw std::invalid_argument("--optidice-alpha needs --algo optidice");
  }
  const AlgoConfig config = resume
                                ? resumed_config(o, resumed_record, run_start, data, o.iterations)
                                : build_config(o, algo, meta, log);
  const fs::path out = o.out;
  if (!resume) lock = prepare_out_dir(out, o.force, false, log);
  std::unique_ptr<Backend> backend = make_backend(o.backend);

  const std::unique_ptr<Trainer> trainer = make_trainer(*backend, data, config);
  if (resume) {
    // The same config and dataset (resumed_config): the trainer continues as the saved one
    // would have. Restored before the metrics file is cut back, so a refusal leaves it whole.
    try {
      restore_checkpoint(*trainer, *run_start.checkpoint);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error("--resume " + o.resume + ": " + run_start.checkpoint_file.string() +
                               ": " + e.what());
    }
  }
  const std::int64_t iterations = common_config(config).iterations;
  if (resume) {
    const fs::path metrics = out / ("metrics." + o.metrics_format);
    const std::int64_t from = run_start.checkpoint->iteration();
    const MetricsResumePoint point = truncate_metrics_after(
        metrics, o.metrics_format == "jsonl", MetricsLog::csv_header(data.num_actions), from);
    run_start.elapsed_s = point.elapsed_s;
    if (o.iterations) {
      // run.json now says how far the run goes, so a later --resume continues to the same end;
      // "extended" keeps the counts it had before.
      nlohmann::json record = resumed_record;
      record["extended"].push_back({{"from_iterations", record.at("config").at("iterations")},
                                    {"to_iterations", iterations},
                                    {"at_iteration", from},
                                    {"command_line", invocation_arguments()},
                                    {"started_at", invocation_started_at()}});
      record["config"] = algo_config_to_json(config).config;
      write_file_atomically(out / "run.json", record.dump(2) + "\n");
    }
    log << "resuming " << out.string() << " from iteration " << from << " of " << iterations << " ("
        << point.rows_dropped << " metrics row" << (point.rows_dropped == 1 ? "" : "s")
        << " after the checkpoint dropped)\n";
  } else {
    // run.json records the period in iterations, so a resumed run keeps the same schedule.
    o.checkpoint_every = o.checkpoint_every.value_or(
        default_checkpoint_every(iterations, common_config(config).log_every));
    const AlgoConfigJson settings = algo_config_to_json(config);
    nlohmann::json record = {{"gladius_version", GLADIUS_VERSION_STRING},
                             {"command_line", invocation_arguments()},
                             {"started_at", invocation_started_at()},
                             {"algo", o.algo},
                             {"preset", o.preset},
                             {"dataset", dataset_given},
                             {"dataset_id", meta.dataset_id},
                             {"env_id", meta.env_id},
                             {"transitions", data.size()},
                             {"obs_dim", data.obs_dim},
                             {"num_actions", data.num_actions},
                             {"backend", backend->name()},
                             {"config", settings.config},
                             {"run", run_options_json(recorded_options(o))}};
    if (!settings.settings.empty()) record["algo_settings"] = settings.settings;
    if (const auto* cql = std::get_if<CqlConfig>(&config)) {
      record["cql"] = {{"alpha", float_json(cql->alpha)},
                       {"target_update_every", cql->target_update_every},
                       {"td_loss", "huber"}};
    }
    if (const auto* optidice = std::get_if<OptiDiceConfig>(&config)) {
      record["optidice"] = {{"alpha", float_json(optidice->alpha)},
                            {"f", "soft-chi2"},
                            {"policy_extraction", "weighted-bc"}};
    }
    write_file_atomically(out / "run.json", record.dump(2) + "\n");
  }

  // From here a stop signal ends the run with a checkpoint.
  std::optional<StopSignalScope> stop_signals;
  if (hooks.handle_stop_signals) stop_signals.emplace();
  const TrainerConfig& common = trainer->common_config();
  log << "training " << algo_title(algo) << " on " << data.size() << " transitions ("
      << trainer->q_layout().spec().describe() << ", " << common.replicas.size() << " replica"
      << (common.replicas.size() == 1 ? "" : "s") << ") on " << backend->name() << "\n";
  train_and_log(o, *backend, *trainer, out, data, run_start, hooks);
}

void add_train_options(CLI::App& cmd, TrainOptions& o) {
  std::vector<std::string> algo_names;
  for (Algo a : all_algos()) algo_names.emplace_back(algo_name(a));
  cmd.add_option("--algo", o.algo, algo_choices() + " (default off-gladius)")
      ->check(CLI::IsMember(algo_names));
  add_number_option(&cmd, "--optidice-alpha", o.optidice_alpha,
                    "OptiDICE: weight of the soft-chi^2 regulariser (default 1)");
  add_number_option(&cmd, "--cql-alpha", o.cql_alpha,
                    "CQL: weight of the conservative term (default 5 on CartPole, else 1)");
  add_number_option(&cmd, "--target-update-every", o.target_update_every,
                    "CQL: iterations between hard target-network updates (default 8000)");
  cmd.add_option("--dataset", o.dataset,
                 "Minari dataset: its folder, its data/ folder or main_data.hdf5, or the id of "
                 "a dataset in the Minari datasets folder (required unless --resume)");
  cmd.add_option("--out", o.out,
                 "Run folder for metrics and checkpoints (required unless --resume)");
  cmd.add_option("--resume", o.resume,
                 "Continue the run in this folder from its latest checkpoint, with the settings "
                 "of its run.json (no other option but --iters N, which trains it on to "
                 "iteration N)");
  add_number_option(&cmd, "--checkpoint-every", o.checkpoint_every,
                    "Iterations between checkpoints (default: a tenth of the run, in whole log "
                    "intervals)");
  add_number_option(&cmd, "--checkpoint-minutes", o.checkpoint_minutes,
                    "Minutes of wall time after which a checkpoint is written anyway (default 10)");
  add_number_option(&cmd, "--keep-checkpoints", o.keep_checkpoints,
                    "Checkpoints kept, the latest (default 3; 0 keeps all)");
  cmd.add_option("--config", o.config, "TOML file of settings (see README)")
      ->check(CLI::ExistingFile);
  cmd.add_option("--backend", o.backend, "cpu or cuda")->check(CLI::IsMember({"cpu", "cuda"}));
  add_number_option(&cmd, "--iters", o.iterations, "Ascent-descent iterations");
  add_number_option(&cmd, "--xi-steps", o.xi_steps, "xi ascent updates per Q descent update");
  add_number_option(&cmd, "--batch", o.batch, "Batch size of each update");
  add_number_option(&cmd, "--gamma", o.gamma, "Discount factor");
  cmd.add_option("--lambda", o.lambda, "Soft-max temperature(s), comma-separated for a grid");
  cmd.add_option("--lr-q", o.lr_q,
                 "Q learning rate(s) (or c1 of the schedule; with --algo cql its learning rate)");
  cmd.add_option("--lr-xi", o.lr_xi, "xi learning rate(s) (or c1 of the schedule)");
  cmd.add_option("--schedule", o.schedule, "constant (Adam) or inverse_time: lr c1/(c2+t)")
      ->check(CLI::IsMember({"constant", "inverse_time"}));
  add_number_option(&cmd, "--schedule-c2", o.schedule_c2, "c2 of the inverse_time schedule");
  cmd.add_option("--hidden", o.hidden, "Hidden widths, e.g. 128,128, or none (linear)");
  cmd.add_option("--preset", o.preset,
                 "Off-GLADIUS settings: paper (Appendix B.2, default), stable (see "
                 "docs/REPRODUCTION.md) or authors (the authors' public tuned setting); "
                 "--config and flags apply on top")
      ->check(CLI::IsMember({"paper", "stable", "authors"}));
  cmd.add_option("--debias-weight", o.debias_weight,
                 "Weight beta in [0,1] of the bias-correction term (1: the paper; list: grid)");
  cmd.add_option("--huber", o.huber,
                 "Huber threshold of the residual penalty (0: squared, the paper; list: grid)");
  cmd.add_option("--abs-residual", o.abs_residual,
                 "1: mean absolute row residual |delta^2 - beta g^2 e^2| (0: off; list: grid)");
  cmd.add_option("--debias-cap", o.debias_cap,
                 "c in (0,1]: a row whose correction beta g^2 e^2 exceeds c delta^2 takes "
                 "(1-c) delta^2 instead (0: off; list: grid)");
  cmd.add_option("--grad-clip", o.grad_clip,
                 "Clip each gradient value to [-c, c] before Adam (0: off; list: grid)");
  cmd.add_option("--weight-decay", o.weight_decay,
                 "Decoupled (AdamW) weight decay of both networks (0: off; list: grid)");
  cmd.add_option("--init-bias", o.init_bias,
                 "Initial output bias of Q and xi: a number, or auto = the dataset's mean "
                 "reward / (1 - gamma) (0: the paper; list: grid)");
  cmd.add_option("--lr-decay", o.lr_decay,
                 "Decay k of both step sizes, lr / (1 + k t) (0: off; list: grid)");
  cmd.add_option("--average-q", o.average_q,
                 "1: act (evaluate, checkpoint first, print) with the mean of Q over the last "
                 "--average-window iterations instead of the last Q (0: off; list: grid)");
  cmd.add_option("--support-filter", o.support_filter,
                 "Threshold tau of the behaviour filter: act with argmax Q over the actions a "
                 "behaviour network gives at least tau times its most likely action's "
                 "probability (0: off, the paper; list: grid)");
  add_number_option(&cmd, "--layer-norm", o.layer_norm,
                    "1: layer norm in every hidden layer of Q and xi, before the ReLU (0: off, "
                    "the paper; CPU backend only)");
  add_number_option(&cmd, "--average-window", o.average_window,
                    "Iterations per window of --average-q (default 1000)");
  add_number_option(&cmd, "--mc-warm-start", o.mc_warm_start,
                    "Iterations at the start that regress Q on the dataset's discounted "
                    "return-to-go instead of the Bellman target (default 0: none)");
  add_number_option(&cmd, "--seed", o.seed, "Seed (first seed with --seeds)");
  add_number_option(&cmd, "--seeds", o.seeds, "Train this many seeds at once as replicas");
  add_number_option(&cmd, "--ensemble", o.ensemble,
                    "K: each run is K replicas that differ in their seed only (--seeds S trains "
                    "S x K), and evaluations act on the mean of their K Q networks; the run's "
                    "return is on its first replica's metrics row (default 1: every replica "
                    "acts alone)");
  add_number_option(&cmd, "--log-every", o.log_every, "Iterations between metric reads");
  cmd.add_option("--metrics-format", o.metrics_format, "csv or jsonl");
  cmd.add_option("--env", o.env,
                 "Evaluate every replica's policy in this environment (CartPole-v1, "
                 "Acrobot-v1, LunarLander-v3) during training");
  add_number_option(&cmd, "--eval-every", o.eval_every,
                    "Iterations between evaluations (default 1000)");
  add_number_option(&cmd, "--eval-episodes", o.eval_episodes,
                    "Episodes per evaluation (default 10)");
  cmd.add_option("--eval-policy", o.eval_policy,
                 "greedy (argmax Q) or softmax (softmax(Q / lambda)) (default greedy)")
      ->check(CLI::IsMember({"greedy", "softmax"}));
  add_number_option(&cmd, "--eval-seed", o.eval_seed,
                    "Evaluation episode i starts from reset(seed + i) (default 0)");
  cmd.add_option("--eval-overlap", o.eval_overlap,
                 "Evaluate on a host thread while the training goes on: auto (on with cuda, off "
                 "with cpu, whose training needs the cores), on or off; the numbers are the same "
                 "(default auto)")
      ->check(CLI::IsMember({"auto", "on", "off"}));
  cmd.add_flag("--force", o.force,
               "Replace a run already in --out (its checkpoints, metrics and run.json are "
               "removed)");
}

void check_train_options(const CLI::App& cmd, const TrainOptions& o) {
  if (!o.resume.empty()) {
    check_resume_alone(cmd);
  } else if (o.dataset.empty() || o.out.empty()) {
    throw std::invalid_argument(std::string(o.dataset.empty() ? "--dataset" : "--out") +
                                " is required (or --resume DIR to continue a run)");
  }
}

void register_train_command(CLI::App& app) {
  auto o = std::make_shared<TrainOptions>();
  CLI::App* cmd =
      app.add_subcommand("train", "Train Off-GLADIUS (or a baseline) on an offline dataset");
  add_train_options(*cmd, *o);
  cmd->callback([o, cmd] {
    check_train_options(*cmd, *o);
    run_train(*o);
  });
}

}  // namespace gladius::cli
