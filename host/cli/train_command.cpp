// gladius train: Off-GLADIUS on a Minari dataset; metrics to DIR/metrics.{csv,jsonl}, the run's
// settings to DIR/run.json, the trained networks to DIR/checkpoint-<iteration>.gckpt.
//
// Settings are layered: library defaults, then the paper's per-environment defaults when the
// dataset names CartPole-v1, Acrobot-v1 or LunarLander-v3, then --config FILE.toml, then flags.
// List-valued flags (--lr-q, --lr-xi, --lambda) and --seeds N make a grid of replicas that
// train together. With --env, every replica's current Q is evaluated in that environment every
// --eval-every iterations (the metrics' eval_return / eval_std columns).
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "gladius/backend.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/dataset.hpp"
#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "host/cli/cli_parsing.hpp"
#include "host/cli/commands.hpp"
#include "host/core/atomic_file.hpp"
#include "host/core/config_json.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

struct TrainOptions {
  std::string dataset, out, config, backend = "cpu", hidden, lr_q, lr_xi, lambda;
  std::string metrics_format = "csv", schedule;
  std::string env, eval_policy = "greedy";
  std::int64_t eval_every = 1000;
  int eval_episodes = 10;
  std::uint64_t eval_seed = 0;
  std::optional<std::int64_t> iterations, log_every;
  std::optional<int> xi_steps, batch, seeds;
  std::optional<float> gamma, schedule_c2;
  std::optional<std::uint64_t> seed;
  bool force = false;
};

bool is_paper_env(const std::string& id) {
  return id == "CartPole-v1" || id == "Acrobot-v1" || id == "LunarLander-v3";
}

OffGladiusConfig build_config(const TrainOptions& o, const MinariMetadata& meta) {
  OffGladiusConfig c;
  if (is_paper_env(meta.env_id)) {
    c = OffGladiusConfig::paper_defaults(meta.env_id);
    std::cout << "using the paper's " << meta.env_id << " defaults (Appendix B.2)\n";
  }
  if (!o.config.empty()) c = load_config_toml(o.config, c);
  if (o.gamma) c.gamma = *o.gamma;
  if (o.batch) c.batch = *o.batch;
  if (o.xi_steps) c.xi_steps = *o.xi_steps;
  if (o.iterations) c.iterations = *o.iterations;
  if (o.log_every) c.log_every = *o.log_every;
  if (!o.hidden.empty()) c.hidden = parse_hidden(o.hidden, "--hidden");
  if (o.schedule_c2) c.schedule_c2 = *o.schedule_c2;
  if (o.schedule == "constant") c.schedule = StepSchedule::kConstant;
  if (o.schedule == "inverse_time") c.schedule = StepSchedule::kInverseTime;

  // The replica grid: every combination of seeds x lr_q x lr_xi x lambda.
  const ReplicaConfig base = c.replicas.front();
  const bool grid = !o.lr_q.empty() || !o.lr_xi.empty() || !o.lambda.empty() || o.seeds || o.seed;
  if (grid) {
    const auto lr_q =
        o.lr_q.empty() ? std::vector<float>{base.lr_q} : parse_positive_list(o.lr_q, "--lr-q");
    const auto lr_xi =
        o.lr_xi.empty() ? std::vector<float>{base.lr_xi} : parse_positive_list(o.lr_xi, "--lr-xi");
    const auto lambda = o.lambda.empty() ? std::vector<float>{base.lambda}
                                         : parse_positive_list(o.lambda, "--lambda");
    const std::uint64_t first_seed = o.seed.value_or(base.seed);
    const int seeds = o.seeds.value_or(1);
    if (seeds < 1) throw std::invalid_argument("--seeds must be at least 1");
    c.replicas.clear();
    for (float q : lr_q)
      for (float x : lr_xi)
        for (float l : lambda)
          for (int s = 0; s < seeds; ++s)
            c.replicas.push_back(
                ReplicaConfig{first_seed + static_cast<std::uint64_t>(s), q, x, l});
  }
  c.validate();
  return c;
}

void prepare_out_dir(const fs::path& out, bool force) {
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) {
    throw std::runtime_error("--out " + out.string() + ": cannot create the run folder (" +
                             ec.message() + ")");
  }
  for (const auto& entry : fs::directory_iterator(out)) {
    const std::string name = entry.path().filename().string();
    if (!force && (name.rfind("checkpoint-", 0) == 0 || name.rfind("metrics.", 0) == 0)) {
      throw std::runtime_error("--out " + out.string() +
                               " already holds a run; choose another folder or pass --force");
    }
  }
}

// Mean and std of one replica's evaluation returns; absent on rows without an evaluation.
struct EvalResult {
  double mean = 0;
  double std = 0;
};
using EvalRow = std::vector<std::optional<EvalResult>>;  // per replica

class MetricsLog {
 public:
  MetricsLog(const fs::path& file, bool jsonl) : jsonl_(jsonl), out_(file, std::ios::trunc) {
    if (!out_) throw std::runtime_error(file.string() + ": cannot open for writing");
    if (!jsonl_) {
      out_ << "iteration,replica,seed,lr_q,lr_xi,lambda,descent_loss,ascent_loss,mean_q,"
              "it_per_s,elapsed_s,eval_return,eval_std\n";
    }
  }
  void write(const TrainingMetrics& m, const OffGladiusConfig& c, double it_per_s, double elapsed,
             const EvalRow& eval) {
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
                               {"it_per_s", it_per_s},
                               {"elapsed_s", elapsed},
                               {"eval_return", e ? nlohmann::json(e->mean) : nlohmann::json()},
                               {"eval_std", e ? nlohmann::json(e->std) : nlohmann::json()}};
        out_ << line.dump() << "\n";
      } else {
        out_ << m.iteration << ',' << r << ',' << rc.seed << ',' << rc.lr_q << ',' << rc.lr_xi
             << ',' << rc.lambda << ',' << m.descent_loss[r] << ',' << m.ascent_loss[r] << ','
             << m.mean_q[r] << ',' << it_per_s << ',' << elapsed << ',';
        if (e) {
          out_ << e->mean << ',' << e->std;
        } else {
          out_ << ',';  // no evaluation on this row: both fields empty
        }
        out_ << '\n';
      }
    }
    out_.flush();
  }

 private:
  bool jsonl_;
  std::ofstream out_;
};

// The environment the policies are evaluated in: it must fit the dataset's observations and
// actions, which is what the Q networks are built for.
void check_eval_env(const TrainOptions& o, const Dataset& data, const MinariMetadata& meta) {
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
    std::cout << "note: evaluating in " << o.env << " though the dataset names " << meta.env_id
              << "\n";
  }
  if (o.eval_every < 1) throw std::invalid_argument("--eval-every must be at least 1");
  if (o.eval_episodes < 1) throw std::invalid_argument("--eval-episodes must be at least 1");
  parse_q_policy_kind(o.eval_policy);
}

// Each replica's current Q policy over the same episodes (seeds eval_seed + i), so rows at
// different iterations compare like with like.
EvalRow evaluate_replicas(const TrainOptions& o, Backend& backend,
                          const OffGladiusTrainer& trainer) {
  EvalRow row;
  const QPolicyKind kind = parse_q_policy_kind(o.eval_policy);
  for (int r = 0; r < trainer.replicas(); ++r) {
    const ReplicaState state = trainer.state(r);
    const auto policy = make_q_policy(backend, trainer.q_layout(), state.q_params, kind,
                                      trainer.config().replicas[static_cast<std::size_t>(r)].lambda,
                                      o.eval_episodes);
    const EvaluationSummary s = evaluate_policy(o.env, *policy, o.eval_episodes, o.eval_seed);
    row.push_back(EvalResult{s.mean, s.std});
  }
  return row;
}

void run_train(const TrainOptions& o) {
  if (o.metrics_format != "csv" && o.metrics_format != "jsonl") {
    throw std::invalid_argument("--metrics-format must be csv or jsonl");
  }
  MinariMetadata meta;
  const Dataset data = load_minari(o.dataset, &meta);
  const bool evaluate = !o.env.empty();
  if (evaluate) {
    check_eval_env(o, data, meta);
  } else if (!meta.env_id.empty()) {
    std::cout << "note: the dataset names " << meta.env_id << "; pass --env " << meta.env_id
              << " to evaluate the policy every --eval-every iterations\n";
  }
  const OffGladiusConfig config = build_config(o, meta);
  const fs::path out = o.out;
  prepare_out_dir(out, o.force);
  std::unique_ptr<Backend> backend = make_backend(o.backend);

  nlohmann::json record = {{"dataset", o.dataset},
                           {"env_id", meta.env_id},
                           {"transitions", data.size()},
                           {"obs_dim", data.obs_dim},
                           {"num_actions", data.num_actions},
                           {"backend", backend->name()},
                           {"config", config_to_json(config)}};
  write_file_atomically(out / "run.json", record.dump(2) + "\n");

  OffGladiusTrainer trainer(*backend, data, config);
  std::cout << "training Off-GLADIUS on " << data.size() << " transitions ("
            << trainer.q_layout().spec().describe() << ", " << config.replicas.size() << " replica"
            << (config.replicas.size() == 1 ? "" : "s") << ") on " << backend->name() << "\n";
  MetricsLog log(out / ("metrics." + o.metrics_format), o.metrics_format == "jsonl");
  const auto start = std::chrono::steady_clock::now();
  auto last = start;
  auto next_multiple = [](std::int64_t at, std::int64_t every) { return (at / every + 1) * every; };
  while (trainer.iteration() < config.iterations) {
    // Chunks end on log and evaluation iterations alike, so evaluations land exactly there.
    std::int64_t stop =
        std::min(next_multiple(trainer.iteration(), config.log_every), config.iterations);
    if (evaluate) stop = std::min(stop, next_multiple(trainer.iteration(), o.eval_every));
    const std::int64_t chunk = stop - trainer.iteration();
    trainer.train(chunk);
    const TrainingMetrics m = trainer.read_metrics();  // waits for the device
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - last).count();
    const double elapsed = std::chrono::duration<double>(now - start).count();
    last = now;
    const double it_per_s = seconds > 0 ? static_cast<double>(chunk) / seconds : 0.0;
    EvalRow eval(config.replicas.size());
    if (evaluate && m.iteration % o.eval_every == 0) {
      eval = evaluate_replicas(o, *backend, trainer);
      last = std::chrono::steady_clock::now();  // it/s counts training, not evaluation
    }
    log.write(m, config, it_per_s, elapsed, eval);
    std::cout << "iteration " << m.iteration << "  descent " << m.descent_loss[0] << "  ascent "
              << m.ascent_loss[0] << "  mean_q " << m.mean_q[0] << "  " << it_per_s << " it/s";
    if (eval[0]) {
      std::cout << "  eval_return " << eval[0]->mean << " +- " << eval[0]->std << " ("
                << o.eval_policy << ", " << o.eval_episodes << " episodes)";
    }
    std::cout << "\n";
    for (std::size_t r = 0; r < m.descent_loss.size(); ++r) {
      if (!std::isfinite(m.descent_loss[r]) || !std::isfinite(m.ascent_loss[r])) {
        throw std::runtime_error("training diverged at iteration " + std::to_string(m.iteration) +
                                 " in replica " + std::to_string(r) +
                                 " (non-finite loss); lower --lr-q / --lr-xi or raise --lambda");
      }
    }
  }
  const fs::path file = out / ("checkpoint-" + std::to_string(trainer.iteration()) + ".gckpt");
  save_checkpoint(file, make_checkpoint(trainer));
  std::cout << "wrote " << file.string() << "\n";
}

}  // namespace

void register_train_command(CLI::App& app) {
  auto o = std::make_shared<TrainOptions>();
  CLI::App* cmd = app.add_subcommand("train", "Train Off-GLADIUS on an offline dataset");
  cmd->add_option("--dataset", o->dataset,
                  "Minari dataset: its folder, its data/ folder or main_data.hdf5")
      ->required();
  cmd->add_option("--out", o->out, "Run folder for metrics and checkpoints")->required();
  cmd->add_option("--config", o->config, "TOML file of settings (see README)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--backend", o->backend, "cpu or cuda")->check(CLI::IsMember({"cpu", "cuda"}));
  cmd->add_option("--iters", o->iterations, "Ascent-descent iterations");
  cmd->add_option("--xi-steps", o->xi_steps, "xi ascent updates per Q descent update");
  cmd->add_option("--batch", o->batch, "Batch size of each update");
  cmd->add_option("--gamma", o->gamma, "Discount factor");
  cmd->add_option("--lambda", o->lambda, "Soft-max temperature(s), comma-separated for a grid");
  cmd->add_option("--lr-q", o->lr_q, "Q learning rate(s) (or c1 of the schedule)");
  cmd->add_option("--lr-xi", o->lr_xi, "xi learning rate(s) (or c1 of the schedule)");
  cmd->add_option("--schedule", o->schedule, "constant (Adam) or inverse_time: lr c1/(c2+t)")
      ->check(CLI::IsMember({"constant", "inverse_time"}));
  cmd->add_option("--schedule-c2", o->schedule_c2, "c2 of the inverse_time schedule");
  cmd->add_option("--hidden", o->hidden, "Hidden widths, e.g. 128,128, or none (linear)");
  cmd->add_option("--seed", o->seed, "Seed (first seed with --seeds)");
  cmd->add_option("--seeds", o->seeds, "Train this many seeds at once as replicas");
  cmd->add_option("--log-every", o->log_every, "Iterations between metric reads");
  cmd->add_option("--metrics-format", o->metrics_format, "csv or jsonl");
  cmd->add_option("--env", o->env,
                  "Evaluate every replica's policy in this environment (CartPole-v1, "
                  "Acrobot-v1, LunarLander-v3) during training");
  cmd->add_option("--eval-every", o->eval_every, "Iterations between evaluations (default 1000)");
  cmd->add_option("--eval-episodes", o->eval_episodes, "Episodes per evaluation (default 10)");
  cmd->add_option("--eval-policy", o->eval_policy,
                  "greedy (argmax Q) or softmax (softmax(Q / lambda)) (default greedy)")
      ->check(CLI::IsMember({"greedy", "softmax"}));
  cmd->add_option("--eval-seed", o->eval_seed,
                  "Evaluation episode i starts from reset(seed + i) (default 0)");
  cmd->add_flag("--force", o->force, "Overwrite a run already in --out");
  cmd->callback([o] { run_train(*o); });
}

}  // namespace gladius::cli
