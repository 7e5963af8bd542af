// gladius._gladius.train: one run of `gladius train` (host/cli/train_run.hpp) from Python
// (docs/DESIGN.md section 14). The keyword arguments arrive as the driver's flags and are parsed
// by the driver's own CLI11 options, so Python and the command line take the same settings
// through one parser, and the run goes through the driver's training loop: its run folder,
// metrics file, checkpoints and divergence checks.
//
// The GIL is released for the whole run. At every chunk end (log, evaluation and checkpoint
// points, and every kPollEvery iterations) of a run in the main thread, the stop hook takes the
// GIL for a moment and runs PyErr_CheckSignals(): Python's own SIGINT handler has only set a flag,
// and this is where KeyboardInterrupt (or whatever a handler the user installed raises) surfaces.
// The run then stops as the driver does on SIGINT, with a checkpoint, and the exception is raised
// in Python. An exception raised by the callback stops the run the same way.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "bindings.hpp"
#include "gladius/backend.hpp"
#include "host/cli/invocation.hpp"
#include "host/cli/stop_signal.hpp"
#include "host/cli/train_run.hpp"
#include "numpy_arrays.hpp"
#include "python_stream.hpp"

namespace nb = nanobind;

namespace gladius::python {
namespace {

// A stop is seen within this many iterations (a chunk end never changes what is trained).
constexpr std::int64_t kPollEvery = 50;

constexpr double kMissing = std::numeric_limits<double>::quiet_NaN();

// The per-replica quantities of a log point, in the order of the metrics file's columns.
const char* const kReplicaKeys[] = {"descent_loss", "ascent_loss",   "mean_q",    "td_term",
                                    "debias_term",  "negative_rows", "max_abs_q", "q_grad_norm",
                                    "xi_grad_norm", "eval_return",   "eval_std"};
constexpr std::size_t kNumReplicaKeys = std::size(kReplicaKeys);

// Every log point of a run, as the metrics file holds them: per key, intervals x replicas
// (NaN where the file's field is empty: the diagnostics of a baseline, an interval without an
// evaluation).
class MetricsHistory {
 public:
  void add(const cli::LoggedInterval& logged) {
    const std::size_t replicas = logged.config.replicas.size();
    replicas_ = replicas;
    iteration_.push_back(logged.metrics.iteration);
    it_per_s_.push_back(logged.it_per_s);
    elapsed_s_.push_back(logged.elapsed_s);
    const TrainingMetrics& m = logged.metrics;
    const auto& probe = logged.probe;
    for (std::size_t r = 0; r < replicas; ++r) {
      const auto& e = logged.eval.at(r);
      const double row[kNumReplicaKeys] = {m.descent_loss[r],
                                           m.ascent_loss[r],
                                           m.mean_q[r],
                                           probe ? m.td_term[r] : kMissing,
                                           probe ? m.debias_term[r] : kMissing,
                                           probe ? m.negative_rows[r] : kMissing,
                                           probe ? m.max_abs_q[r] : kMissing,
                                           probe ? probe->q_grad_norm[r] : kMissing,
                                           probe ? probe->xi_grad_norm[r] : kMissing,
                                           e ? e->mean : kMissing,
                                           e ? e->std : kMissing};
      for (std::size_t k = 0; k < kNumReplicaKeys; ++k) values_[k].push_back(row[k]);
      if (probe) {
        actions_ = probe->greedy_share[r].size();
        greedy_share_.insert(greedy_share_.end(), probe->greedy_share[r].begin(),
                             probe->greedy_share[r].end());
      }
    }
  }

  // The whole run: "iteration", "it_per_s", "elapsed_s" of shape (intervals,), the per-replica
  // keys (intervals, replicas), and for Off-GLADIUS "greedy_share" (intervals, replicas,
  // actions).
  nb::dict all() const { return slice(0, iteration_.size(), true); }
  // The last log point alone: scalars, (replicas,) and (replicas, actions).
  nb::dict last() const { return slice(iteration_.size() - 1, iteration_.size(), false); }

 private:
  nb::dict slice(std::size_t begin, std::size_t end, bool with_time_axis) const {
    const std::size_t n = end - begin;
    const std::size_t r = replicas_;
    nb::dict d;
    if (with_time_axis) {
      d["iteration"] = numpy_array(
          std::vector<std::int64_t>(iteration_.begin() + begin, iteration_.begin() + end), {n});
      d["it_per_s"] =
          numpy_array(std::vector<double>(it_per_s_.begin() + begin, it_per_s_.begin() + end), {n});
      d["elapsed_s"] = numpy_array(
          std::vector<double>(elapsed_s_.begin() + begin, elapsed_s_.begin() + end), {n});
    } else {
      d["iteration"] = nb::int_(iteration_[begin]);
      d["it_per_s"] = nb::float_(it_per_s_[begin]);
      d["elapsed_s"] = nb::float_(elapsed_s_[begin]);
    }
    for (std::size_t k = 0; k < kNumReplicaKeys; ++k) {
      std::vector<double> v(values_[k].begin() + begin * r, values_[k].begin() + end * r);
      d[kReplicaKeys[k]] =
          with_time_axis ? numpy_array(std::move(v), {n, r}) : numpy_array(std::move(v), {r});
    }
    if (actions_ > 0 && greedy_share_.size() == iteration_.size() * r * actions_) {
      const std::size_t a = actions_;
      std::vector<double> v(greedy_share_.begin() + begin * r * a,
                            greedy_share_.begin() + end * r * a);
      d["greedy_share"] =
          with_time_axis ? numpy_array(std::move(v), {n, r, a}) : numpy_array(std::move(v), {r, a});
    }
    return d;
  }

  std::size_t replicas_ = 0;
  std::size_t actions_ = 0;
  std::vector<std::int64_t> iteration_;
  std::vector<double> it_per_s_, elapsed_s_;
  std::vector<double> values_[kNumReplicaKeys];
  std::vector<double> greedy_share_;
};

// The flags as CLI11 holds them: (name without dashes, whether it takes a value, help text).
nb::list train_flags() {
  CLI::App app;
  cli::TrainOptions options;
  cli::add_train_options(app, options);
  nb::list flags;
  for (const CLI::Option* option : app.get_options()) {
    const std::string name = option->get_name();
    if (name == "--help" || name.rfind("--", 0) != 0) continue;
    flags.append(
        nb::make_tuple(name.substr(2), option->get_expected_max() != 0, option->get_description()));
  }
  return flags;
}

nb::dict train(const std::vector<std::string>& args, nb::object callback, bool verbose) {
  CLI::App app{"gladius.train"};
  cli::TrainOptions options;
  cli::add_train_options(app, options);
  std::vector<const char*> argv = {"gladius.train"};
  for (const std::string& a : args) argv.push_back(a.c_str());
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    throw std::invalid_argument(e.what());
  }
  cli::check_train_options(app, options);
  // run.json records the call as the flags it became, and when it started.
  cli::record_invocation(static_cast<int>(argv.size()), argv.data());
  const std::string run_folder = options.resume.empty() ? options.out : options.resume;

  PythonStdoutBuffer python_stdout;
  NullBuffer nothing;
  std::ostream out(verbose ? static_cast<std::streambuf*>(&python_stdout) : &nothing);

  MetricsHistory history;
  std::optional<nb::python_error> raised;  // what stopped the run from Python
  cli::TrainHooks hooks;
  hooks.out = &out;
  hooks.handle_stop_signals = false;  // Python's handlers stay; the stop hook asks them
  // Python runs signal handlers in the main thread only: a run in another thread is stopped by
  // its callback alone, and never waits for the GIL between log points.
  const bool main_thread =
      nb::cast<unsigned long>(
          nb::module_::import_("threading").attr("main_thread")().attr("ident")) ==
      PyThread_get_thread_ident();
  hooks.poll_every = main_thread ? kPollEvery : 0;
  hooks.stop_requested = [&raised, main_thread]() {
    if (raised || !main_thread) return raised.has_value();
    nb::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) raised.emplace();  // fetches the handler's exception
    return raised.has_value();
  };
  hooks.on_log = [&](const cli::LoggedInterval& logged) {
    history.add(logged);
    if (callback.is_none() || raised) return;
    nb::gil_scoped_acquire gil;
    try {
      callback(history.last());
    } catch (nb::python_error& e) {
      raised.emplace(std::move(e));
    }
  };

  try {
    nb::gil_scoped_release release;
    cli::run_train(options, hooks);
    out.flush();
  } catch (const cli::StoppedBySignal& stop) {
    if (!raised) throw;
    if (raised->matches(PyExc_KeyboardInterrupt)) {
      const std::string message =
          std::string(stop.what()) + ", or gladius.resume('" + run_folder + "') from Python";
      PyErr_SetString(PyExc_KeyboardInterrupt, message.c_str());
      throw nb::python_error();
    }
    throw std::move(*raised);
  }
  // Raised at the last log point, or interrupted in the last chunk: the run is complete, and the
  // exception still reaches Python.
  if (raised) throw std::move(*raised);
  return history.all();
}

}  // namespace

void bind_train(nb::module_& m) {
  m.def("train_flags", &train_flags,
        "The flags of `gladius train`: (name without the leading dashes, takes a value, help).");
  m.def("train", &train, nb::arg("args"), nb::arg("callback").none(), nb::arg("verbose"),
        "Runs `gladius train ARGS`; returns the metrics of every log point.");
  m.def("cuda_available", &cuda_available, "Whether a usable CUDA device is present.");
}

}  // namespace gladius::python
