// gladius sweep: expands a grid file (host/core/sweep_grid.hpp) into runs and trains them, the
// runs that differ only in per-replica values packed into one trainer as replicas; writes
// DIR/results.csv (DIR/results-shard-i-of-N.csv with --shard) and DIR/curves/<id>.csv.
// gladius sweep-merge: joins the shard tables of DIR into DIR/results.csv.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <future>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "gladius/backend.hpp"
#include "gladius/dataset.hpp"
#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/trainer.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/replica_evaluation.hpp"
#include "host/cli/run_folder.hpp"
#include "host/cli/sweep_mpi.hpp"
#include "host/cli/sweep_results.hpp"
#include "host/cli/training_loop.hpp"
#include "host/core/atomic_file.hpp"
#include "host/core/sweep_grid.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

struct SweepOptions {
  std::string grid, out, backend = "cpu", shard, eval_overlap = "auto";
  bool mpi = false;
  bool plan = false;
};

// What evaluation a group gets: none for env "none".
struct EvalSettings {
  bool enabled = false;
  std::int64_t every = 1000;
  int episodes = 10;
  bool beside = false;  // on a host thread beside the training (--eval-overlap)
};

// The settings every run of a group shares: the algorithm's defaults for the environment,
// then the grid's scalars (xi_steps where the algorithm has it) and the group's cql_alpha; the
// replicas are the group's runs.
AlgoConfig group_config(const SweepGrid& grid, const std::vector<SweepRun>& group) {
  const SweepRun& first = group.front();
  AlgoConfig config = default_algo_config(first.algo, grid.datasets[first.dataset].env);
  TrainerConfig& c = common_config(config);
  if (grid.iterations) c.iterations = *grid.iterations;
  if (grid.batch) c.batch = *grid.batch;
  if (grid.log_every) c.log_every = *grid.log_every;
  if (grid.hidden) c.hidden = *grid.hidden;
  c.replicas.clear();
  for (const SweepRun& r : group) c.replicas.push_back({r.seed, r.lr_q, r.lr_xi, r.lambda});
  if (auto* gladius = std::get_if<OffGladiusConfig>(&config)) {
    if (grid.xi_steps) gladius->xi_steps = *grid.xi_steps;
  }
  if (auto* cql = std::get_if<CqlConfig>(&config))
    cql->alpha = first.cql_alpha.value_or(cql->alpha);
  validate(config);
  return config;
}

// Trains one group to its iterations, reading metrics every log_every and evaluating every
// eval_every iterations and at the end; writes each run's curve and returns its result row.
std::vector<SweepResult> train_group(Backend& backend, Trainer& trainer, const EvalSettings& eval,
                                     const SweepDataset& dataset,
                                     const std::vector<SweepRun>& group, const fs::path& out) {
  const TrainerConfig& config = trainer.common_config();
  const std::size_t R = group.size();
  std::vector<std::ostringstream> curves(R);
  for (auto& c : curves) c << "iteration,descent_loss,ascent_loss,mean_q,eval_return\n";
  std::vector<SweepResult> results(R);
  std::vector<std::int64_t> stops = {config.log_every};
  if (eval.enabled) stops.push_back(eval.every);
  // A row of the curves, with its evaluation (done, or on CUDA running on a host thread beside
  // the training until the next log point; docs/DESIGN.md section 13).
  struct Row {
    TrainingMetrics metrics;
    std::vector<EvaluationSummary> returns;
    std::future<std::vector<EvaluationSummary>> running;
  };
  std::optional<Row> pending;
  auto emit = [&](Row& row) {
    if (row.running.valid()) row.returns = row.running.get();
    const TrainingMetrics& m = row.metrics;
    for (std::size_t r = 0; r < R; ++r) {
      if (!std::isfinite(m.descent_loss[r]) || !std::isfinite(m.ascent_loss[r])) {
        // A diverged run is a result, not a reason to drop the rest of the sweep.
        std::cout << "note: " << group[r].name << " diverged at iteration " << m.iteration << "\n";
      }
      curves[r] << m.iteration << ',' << format_exact(m.descent_loss[r]) << ','
                << format_exact(m.ascent_loss[r]) << ',' << format_exact(m.mean_q[r]) << ',';
      SweepResult& res = results[r];
      res.final_descent_loss = m.descent_loss[r];
      if (!row.returns.empty()) {
        const double v = row.returns[r].mean;
        curves[r] << format_exact(v);
        res.final_eval_return = v;
        res.best_eval_return = std::max(res.best_eval_return.value_or(v), v);
      }
      curves[r] << '\n';
    }
  };
  run_training_loop(trainer, config.iterations, stops, [&](std::int64_t) {
    Row row{trainer.read_metrics(), {}, {}};
    if (pending) {
      emit(*pending);
      pending.reset();
    }
    const bool done = row.metrics.iteration == config.iterations;
    if (eval.enabled && (row.metrics.iteration % eval.every == 0 || done)) {
      cli::PolicySnapshot snapshot = cli::snapshot_policies(backend, trainer);
      if (eval.beside && !done) {
        row.running = start_evaluation(std::move(snapshot), dataset.env, QPolicyKind::kGreedy,
                                       eval.episodes, 0);
        pending = std::move(row);
        return;
      }
      row.returns =
          cli::evaluate_snapshot(snapshot, dataset.env, QPolicyKind::kGreedy, eval.episodes, 0);
    }
    emit(row);
  });
  if (pending) emit(*pending);
  for (std::size_t r = 0; r < R; ++r) {
    SweepResult& res = results[r];
    res.run = group[r];
    res.env = dataset.env;
    res.iterations = trainer.iteration();
    res.curve = "curves/" + std::to_string(group[r].id) + ".csv";
    write_file_atomically(out / res.curve, curves[r].str());
  }
  return results;
}

// A [[dataset]] path is a file or folder relative to the grid file or, when there is none, a
// Minari dataset id.
fs::path dataset_location(const SweepDataset& dataset) {
  std::error_code ec;
  if (fs::exists(dataset.path, ec)) return dataset.path;
  try {
    check_minari_dataset_id(dataset.given);
  } catch (const std::invalid_argument&) {
    throw std::runtime_error("dataset " + dataset.path +
                             ": does not exist; pass the path of a Minari dataset (relative to the "
                             "grid file) or the id of a local Minari dataset");
  }
  try {
    return resolve_minari_dataset(dataset.given);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error("dataset " + dataset.path + " does not exist, and " + e.what());
  }
}

std::vector<SweepResult> run_group(const SweepGrid& grid, const std::vector<SweepRun>& group,
                                   Backend& backend, const fs::path& out,
                                   const std::string& eval_overlap) {
  const SweepRun& first = group.front();
  const SweepDataset& dataset = grid.datasets[first.dataset];
  const AlgoConfig config = group_config(grid, group);
  MinariMetadata meta;
  const Dataset data = load_minari(dataset_location(dataset), &meta);
  for (const std::string& warning : meta.warnings)
    std::cerr << "gladius: warning: " << warning << "\n";
  EvalSettings eval;
  eval.enabled = dataset.env != "none";
  eval.every = grid.eval_every.value_or(eval.every);
  eval.episodes = grid.eval_episodes.value_or(eval.episodes);
  eval.beside = evaluates_beside(eval_overlap, backend);
  std::cout << "training " << group.size() << " run" << (group.size() == 1 ? "" : "s") << " of "
            << dataset.label << "/" << algo_name(first.algo) << " on " << backend.name() << "\n";
  const std::unique_ptr<Trainer> trainer = make_trainer(backend, data, config);
  if (eval.enabled) {
    check_q_network_fits(trainer->q_layout().spec(), dataset.env, "dataset " + dataset.path);
  }
  return train_group(backend, *trainer, eval, dataset, group, out);
}

void run_sweep(const SweepOptions& o, const MpiWorld* world) {
  const SweepGrid grid = load_sweep_grid(o.grid);
  const std::vector<SweepRun> all = expand_sweep(grid);
  std::optional<std::pair<std::size_t, std::size_t>> shard;
  if (!o.shard.empty()) shard = parse_shard(o.shard);
  if (world != nullptr) {  // one shard per rank
    shard = std::make_pair(static_cast<std::size_t>(world->rank),
                           static_cast<std::size_t>(world->size));
  }
  const std::vector<SweepRun> mine = shard ? shard_runs(all, shard->first, shard->second) : all;
  const auto groups = pack_runs(mine);
  std::cout << all.size() << " runs in the grid; this " << (shard ? "shard" : "sweep") << " trains "
            << mine.size() << " in " << groups.size() << " group" << (groups.size() == 1 ? "" : "s")
            << "\n";
  if (o.plan) {
    for (std::size_t g = 0; g < groups.size(); ++g) {
      for (const SweepRun& r : groups[g]) {
        std::cout << "run " << r.id << " group " << g << " " << r.name << "\n";
      }
    }
    return;
  }
  const fs::path out = o.out;
  // One process per results table: shards share the folder, two sweeps of one shard do not.
  const RunFolderLock lock(out, "--out", results_file_name(shard) + ".lock");
  // Under MPI each rank of a host takes its own GPU.
  std::unique_ptr<Backend> backend = world != nullptr && o.backend == "cuda"
                                         ? make_cuda_backend(world->local_rank)
                                         : make_backend(o.backend);
  std::vector<SweepResult> results;
  for (const auto& group : groups) {
    auto part = run_group(grid, group, *backend, out, o.eval_overlap);
    results.insert(results.end(), part.begin(), part.end());
  }
  std::sort(results.begin(), results.end(),
            [](const SweepResult& a, const SweepResult& b) { return a.run.id < b.run.id; });
  if (world != nullptr) {
    gather_results(*world, format_results_table(results), out);
    if (world->rank == 0) std::cout << "wrote " << (out / "results.csv").string() << "\n";
    return;
  }
  const fs::path table = out / results_file_name(shard);
  write_file_atomically(table, format_results_table(results));
  std::cout << "wrote " << table.string() << "\n";
}

// With --mpi every rank runs the sweep; an error on one rank aborts them all.
void run_sweep_command(const SweepOptions& o) {
  if (!o.mpi) return run_sweep(o, nullptr);
  if (!o.shard.empty()) {
    throw std::invalid_argument(
        "--mpi and --shard exclude each other: under MPI rank r of G "
        "trains shard r/G");
  }
  const MpiWorld world = start_mpi();
  try {
    run_sweep(o, &world);
  } catch (const std::exception& e) {
    std::cerr << "gladius: error: rank " << world.rank << ": " << e.what() << "\n";
    abort_mpi();
  }
  finish_mpi();
}

}  // namespace

void register_sweep_command(CLI::App& app) {
  auto o = std::make_shared<SweepOptions>();
  CLI::App* cmd = app.add_subcommand("sweep", "Train every run of a grid file (see README)");
  cmd->add_option("--grid", o->grid, "Grid TOML file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "Sweep folder for results.csv and curves/")->required();
  cmd->add_option("--backend", o->backend, "cpu or cuda")->check(CLI::IsMember({"cpu", "cuda"}));
  cmd->add_option("--shard", o->shard,
                  "i/N: train only the runs whose id % N == i (e.g. $SLURM_ARRAY_TASK_ID/8)");
  cmd->add_flag("--plan", o->plan, "Print the runs and their groups, train nothing");
  cmd->add_option("--eval-overlap", o->eval_overlap,
                  "Evaluate on a host thread while the training goes on: auto (on with cuda, off "
                  "with cpu), on or off; the numbers are the same (default auto)")
      ->check(CLI::IsMember({"auto", "on", "off"}));
  cmd->add_flag("--mpi", o->mpi,
                "Under mpirun -np G: rank r trains shard r/G (on GPU r of its host with "
                "--backend cuda) and rank 0 writes results.csv");
  cmd->callback([o] { run_sweep_command(*o); });

  auto dir = std::make_shared<std::string>();
  CLI::App* merge = app.add_subcommand(
      "sweep-merge", "Join DIR/results-shard-i-of-N.csv into DIR/results.csv, sorted by id");
  merge->add_option("--out", *dir, "Sweep folder the shards wrote to")->required();
  merge->callback([dir] {
    const std::size_t n = merge_shard_tables(*dir);
    std::cout << "merged " << n << " runs into " << (fs::path(*dir) / "results.csv").string()
              << "\n";
  });
}

}  // namespace gladius::cli
