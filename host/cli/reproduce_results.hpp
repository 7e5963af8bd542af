// The outputs of `gladius reproduce` made from its runs' metrics: the tidy learning curves
// (curves.csv), and per environment and algorithm the summary of Figure 1's panels
// (results.csv, results.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace gladius::cli {

// One evaluation of one seed.
struct CurvePoint {
  std::uint64_t seed;
  std::int64_t iteration;
  double eval_return;
};

// The evaluation rows of a training run's metrics.csv (rows whose eval_return is filled), in
// file order. Throws std::runtime_error naming the file and line for a missing column or a
// field that is not a number.
std::vector<CurvePoint> read_curve_points(const std::filesystem::path& metrics_csv);

// The mean episode return a `gladius collect` dataset records in DIR/collection.json. Throws
// std::runtime_error naming the file when it is missing or has no such number.
double dataset_mean_return(const std::filesystem::path& dataset_dir);

struct RunCurves {
  std::string env, algo;
  std::vector<CurvePoint> points;
};

struct RunSummary {
  std::string env, algo;
  int seeds = 0;
  // Per seed the mean of its last kFinalEvaluations evaluations; then mean and population std
  // (ddof 0) over the seeds.
  double final_mean = 0, final_std = 0;
  // The largest mean over seeds of one evaluation, and its iteration.
  double best_mean = 0;
  std::int64_t best_iteration = 0;
  double dataset_mean_return = 0;
  double solved_threshold = 0;
  std::int64_t iterations = 0;  // the last evaluated iteration
  double wall_seconds = 0;
};

inline constexpr int kFinalEvaluations = 5;

// Throws std::runtime_error naming the run when it has no evaluation.
RunSummary summarize_run(const RunCurves& curves, double dataset_mean_return,
                         double solved_threshold, double wall_seconds);

// env,algo,seed,iteration,eval_return: one row per evaluation of every seed of every run.
std::string format_curves_csv(const std::vector<RunCurves>& runs);

// One row per run: env, algo, seeds, final_return_mean, final_return_std, best_mean_eval,
// best_mean_eval_iteration, dataset_mean_return, solved_threshold, solved, iterations, wall_s.
std::string format_results_csv(const std::vector<RunSummary>& summaries);

// The same as a Markdown table under a title, `settings` (one line saying how the data and runs
// were made) and a note on how the numbers are computed.
std::string format_results_markdown(const std::vector<RunSummary>& summaries,
                                    const std::string& settings);

}  // namespace gladius::cli
