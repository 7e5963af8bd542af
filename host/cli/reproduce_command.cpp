// gladius reproduce: the paper's whole Figure-1 experiment in one command. Per environment it
// trains the PPO behaviour policy (gladius ppo), collects the mixed dataset (gladius collect),
// then trains every algorithm of --algos with the seeds as replicas of one run (gladius train),
// each a child process of this same executable with its output in DIR/E/<name>.log, several side
// by side. It then writes DIR/curves.csv, DIR/results.csv and DIR/results.md, and renders
// DIR/curves.png and DIR/curves.svg with matplotlib.
//
// gladius reproduce --plot-only DIR renders the curves of an existing folder again.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>

#include "gladius/backend.hpp"
#include "gladius/evaluation.hpp"
#include "host/cli/child_process.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/curve_plotting.hpp"
#include "host/cli/number_options.hpp"
#include "host/cli/progress_printer.hpp"
#include "host/cli/reproduce_plan.hpp"
#include "host/cli/reproduce_results.hpp"
#include "host/cli/task_runner.hpp"
#include "host/core/atomic_file.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

// The file that marks a folder as this command's, so that --force never removes anything else.
constexpr const char* kMarker = "reproduce.json";
constexpr double kStatusEverySeconds = 5.0;

struct ReproduceOptions {
  std::string out, plot_only;
  std::string envs = "CartPole-v1,Acrobot-v1,LunarLander-v3";
  std::string algos = "paper,stable,cql,optidice";
  std::string backend, behavior = "ppo";
  std::optional<int> seeds, jobs;
  int ensemble = 1;
  std::uint64_t data_seed = 0;
  bool quick = false, force = false, require_plots = false;
};

std::vector<std::string> env_names() {
  std::vector<std::string> names;
  for (const ReproduceEnv& e : reproduce_envs()) names.push_back(e.id);
  return names;
}

std::vector<std::string> algo_names() {
  std::vector<std::string> names;
  for (const ReproduceAlgo& a : reproduce_algos()) names.push_back(a.name);
  return names;
}

// --behavior: "ppo", or a heuristic that every chosen environment has.
void check_behavior(const std::string& behavior, const std::vector<std::string>& envs) {
  if (behavior == "ppo") return;
  if (behavior != "heuristic" && behavior.rfind("heuristic:", 0) != 0) {
    throw std::invalid_argument("--behavior must be ppo or heuristic:EPS (EPS in [0, 1]), not '" +
                                behavior + "'");
  }
  for (const std::string& env : envs) {
    try {
      make_batch_policy(behavior, env, 1);
    } catch (const std::exception& e) {
      throw std::invalid_argument("--behavior " + behavior + ": " + e.what());
    }
  }
}

ReproduceSettings settings_from(const ReproduceOptions& o) {
  ReproduceSettings s;
  s.envs = parse_name_list(o.envs, env_names(), "--envs");
  s.algos = parse_name_list(o.algos, algo_names(), "--algos");
  s.quick = o.quick;
  s.seeds = o.seeds.value_or(o.quick ? 2 : 5);
  if (s.seeds < 1) throw std::invalid_argument("--seeds must be at least 1");
  if (o.ensemble < 1) throw std::invalid_argument("--ensemble must be at least 1");
  s.ensemble = o.ensemble;
  check_behavior(o.behavior, s.envs);
  s.behavior = o.behavior;
  s.data_seed = o.data_seed;
  if (!o.backend.empty()) {
    s.backend = o.backend;
    if (s.backend == "cuda" && !cuda_available()) {
      throw std::invalid_argument(
          "--backend cuda: no usable GPU (or this gladius was built without CUDA); pass "
          "--backend cpu");
    }
  } else if (o.quick) {
    s.backend = "cpu";
  } else {
    s.backend = cuda_available() ? "cuda" : "cpu";
    if (s.backend == "cpu") {
      std::cout << "note: no usable GPU, so the runs train on the CPU (the full experiment "
                   "then takes hours; --quick is the CI-sized one)\n";
    }
  }
  return s;
}

// DIR must be new or empty; --force replaces one that an earlier reproduce wrote.
void prepare_out_dir(const fs::path& out, bool force) {
  if (fs::exists(out) && !fs::is_directory(out)) {
    throw std::invalid_argument("--out " + out.string() + " is a file, not a folder");
  }
  if (fs::exists(out) && !fs::is_empty(out)) {
    if (!force) {
      throw std::invalid_argument("--out " + out.string() +
                                  " exists and is not empty; choose another folder or pass "
                                  "--force to replace it");
    }
    if (!fs::exists(out / kMarker)) {
      throw std::invalid_argument(std::string("--force replaces only a folder that gladius "
                                              "reproduce wrote (it holds ") +
                                  kMarker + "), and " + out.string() +
                                  " has none; remove it yourself or choose another folder");
    }
    fs::remove_all(out);
  }
  fs::create_directories(out);
}

int default_jobs(const ReproducePlan& plan) {
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  // The largest phase: the training runs (at least one per environment, as the data tasks).
  return std::min(static_cast<int>(std::max<std::size_t>(plan.runs.size(), 1)), cores);
}

// OpenMP threads per child, so that the children side by side share the cores rather than each
// starting one thread per core; an OMP_NUM_THREADS of the caller's wins.
std::vector<std::pair<std::string, std::string>> child_environment(int jobs) {
  if (std::getenv("OMP_NUM_THREADS") != nullptr) return {};
  const int cores = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  return {{"OMP_NUM_THREADS", std::to_string(std::max(1, cores / jobs))}};
}

std::string describe_settings(const ReproduceSettings& s, const ReproduceScale& scale) {
  std::ostringstream d;
  d << (s.quick ? "**--quick** (CI-sized, not the paper's numbers): " : "") << "datasets of "
    << scale.behavior_transitions << " behaviour ("
    << (s.behavior == "ppo" ? "PPO policy of gladius ppo, 30% random actions" : s.behavior)
    << ") + " << scale.random_transitions << " uniform-random transitions, data seed "
    << s.data_seed << "; " << s.seeds << " seeds per run as replicas"
    << (s.ensemble > 1 ? ", each an ensemble of " + std::to_string(s.ensemble) +
                             " replicas that differ in their seed and act on their mean Q"
                       : std::string())
    << ", evaluated every " << scale.eval_every << " iterations over " << scale.eval_episodes
    << " greedy episodes; backend " << s.backend
    << ". paper, stable and authors are Off-GLADIUS (gladius train --preset NAME).";
  return d.str();
}

nlohmann::json plan_record(const ReproduceSettings& s, const ReproducePlan& plan, int jobs) {
  nlohmann::json tasks = nlohmann::json::array();
  for (const Task& t : plan.tasks) {
    tasks.push_back({{"name", t.name}, {"args", t.args}, {"log", t.log.string()}});
  }
  return {{"envs", s.envs},
          {"algos", s.algos},
          {"seeds", s.seeds},
          {"ensemble", s.ensemble},
          {"backend", s.backend},
          {"behavior", s.behavior},
          {"data_seed", s.data_seed},
          {"quick", s.quick},
          {"jobs", jobs},
          {"tasks", tasks}};
}

// Renders the curves; a missing matplotlib fails the command only under --require-plots.
void plot(const fs::path& out, bool require_plots) {
  const PlotOutcome outcome = render_curves(out);
  if (outcome.rendered) {
    std::cout << outcome.message << "\n";
    return;
  }
  if (require_plots) throw std::runtime_error(outcome.message);
  std::cerr << "gladius: warning: " << outcome.message << "\n";
}

void write_results(const ReproduceSettings& s, const ReproducePlan& plan,
                   const std::vector<double>& seconds, const fs::path& out) {
  std::vector<RunCurves> curves;
  std::vector<RunSummary> summaries;
  for (const ReproduceRun& run : plan.runs) {
    const auto env = std::find(s.envs.begin(), s.envs.end(), run.env) - s.envs.begin();
    RunCurves c{run.env, run.algo, read_curve_points(run.dir / "metrics.csv")};
    summaries.push_back(summarize_run(c, dataset_mean_return(plan.datasets.at(env)),
                                      solved_threshold(run.env), seconds.at(run.task)));
    curves.push_back(std::move(c));
  }
  const std::string markdown =
      format_results_markdown(summaries, describe_settings(s, reproduce_scale(s.quick)));
  write_file_atomically(out / "curves.csv", format_curves_csv(curves));
  write_file_atomically(out / "results.csv", format_results_csv(summaries));
  write_file_atomically(out / "results.md", markdown);
  std::cout << "\n"
            << markdown << "\nwrote " << (out / "results.csv").string() << ", "
            << (out / "results.md").string() << " and " << (out / "curves.csv").string() << "\n";
}

void run_reproduce(const ReproduceOptions& o) {
  if (!o.plot_only.empty()) {
    const fs::path dir = o.plot_only;
    for (const char* name : {"curves.csv", "results.csv"}) {
      if (!fs::exists(dir / name)) {
        throw std::invalid_argument("--plot-only " + dir.string() + ": no " + name +
                                    " (written by a finished gladius reproduce)");
      }
    }
    plot(dir, o.require_plots);
    return;
  }
  if (o.out.empty()) throw std::invalid_argument("--out DIR is required (or --plot-only DIR)");
  const ReproduceSettings settings = settings_from(o);
  const fs::path out = o.out;
  const ReproducePlan plan = plan_reproduction(settings, out);
  const int jobs = o.jobs.value_or(default_jobs(plan));
  if (jobs < 1) throw std::invalid_argument("--jobs must be at least 1");
  const std::string self = current_executable().string();
  prepare_out_dir(out, o.force);
  for (const std::string& env : settings.envs) fs::create_directories(out / env);
  write_file_atomically(out / kMarker, plan_record(settings, plan, jobs).dump(2) + "\n");
  std::cout << "reproducing Figure 1 in " << out.string() << ": " << plan.tasks.size() << " runs ("
            << plan.tasks.size() - plan.runs.size() << " for the data, " << plan.runs.size()
            << " training), up to " << jobs << " at once, training on " << settings.backend << "\n"
            << std::flush;
  ProgressPrinter progress(std::cout, kStatusEverySeconds);
  const std::vector<double> seconds =
      run_tasks(self, plan.tasks, jobs, child_environment(jobs), progress);
  write_results(settings, plan, seconds, out);
  plot(out, o.require_plots);
}

}  // namespace

void register_reproduce_command(CLI::App& app) {
  auto o = std::make_shared<ReproduceOptions>();
  CLI::App* cmd = app.add_subcommand(
      "reproduce",
      "Run the paper's Figure-1 experiment: PPO behaviour, datasets, every algorithm, results "
      "and learning curves");
  CLI::Option* out = cmd->add_option("--out", o->out, "Output folder (must be new or empty)");
  cmd->add_option("--envs", o->envs,
                  "Comma-separated: CartPole-v1, Acrobot-v1, LunarLander-v3 (default all)");
  cmd->add_option("--algos", o->algos,
                  "Comma-separated: paper, stable, authors (Off-GLADIUS presets), cql, optidice "
                  "(default paper,stable,cql,optidice)");
  cmd->add_option("--seeds", o->seeds, "Seeds per run, trained as replicas (default 5; 2 --quick)");
  add_number_option(cmd, "--ensemble", o->ensemble,
                    "K: every seed of every algorithm is K replicas that differ in their seed "
                    "and act on their mean Q (gladius train --ensemble; default 1)");
  cmd->add_option("--backend", o->backend,
                  "cuda or cpu for the training runs (default cuda when a GPU is usable; cpu "
                  "with --quick)")
      ->check(CLI::IsMember({"cpu", "cuda"}));
  cmd->add_flag("--quick", o->quick,
                "CI-sized: 20k-transition datasets, PPO of at most 20k steps, 400 iterations of "
                "batch 256 evaluated every 100 over 3 episodes, 2 seeds, on the CPU");
  cmd->add_option("--behavior", o->behavior,
                  "ppo (train one per environment, the paper's) or heuristic:EPS (the "
                  "environment's heuristic with random actions of probability EPS)");
  cmd->add_option("--data-seed", o->data_seed,
                  "Seed of gladius ppo and gladius collect (default 0)");
  cmd->add_option("--jobs", o->jobs,
                  "Runs side by side (default: the training runs, at most the CPU cores)");
  cmd->add_flag("--force", o->force, "Replace an --out folder an earlier reproduce wrote");
  cmd->add_flag("--require-plots", o->require_plots,
                "Fail when the curves cannot be plotted (python3 or matplotlib missing)");
  cmd->add_option("--plot-only", o->plot_only,
                  "Only render DIR/curves.png and curves.svg again from DIR/curves.csv")
      ->excludes(out);
  cmd->callback([o] { run_reproduce(*o); });
}

}  // namespace gladius::cli
