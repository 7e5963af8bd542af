#include "host/cli/reproduce_results.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "host/cli/progress_printer.hpp"
#include "host/cli/sweep_results.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

template <class T>
T parse_number(const std::string& text, const fs::path& file, std::size_t line_no,
               const char* column) {
  T value{};
  const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
  if (r.ec != std::errc{} || r.ptr != text.data() + text.size()) {
    throw std::runtime_error(file.string() + " line " + std::to_string(line_no) + ": " + column +
                             " '" + text + "' is not a number");
  }
  return value;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name,
                   const fs::path& file) {
  const auto it = std::find(header.begin(), header.end(), name);
  if (it == header.end()) {
    throw std::runtime_error(file.string() + ": no " + name +
                             " column (is it a gladius train metrics.csv?)");
  }
  return static_cast<std::size_t>(it - header.begin());
}

std::string fixed(double value, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << value;
  return s.str();
}

// A Markdown cell for a negative number: a real minus sign reads better in a table.
std::string md_number(double value, int digits) {
  std::string text = fixed(value, digits);
  if (text.rfind('-', 0) == 0) text = "\u2212" + text.substr(1);
  return text;
}

}  // namespace

std::vector<CurvePoint> read_curve_points(const fs::path& metrics_csv) {
  std::ifstream in(metrics_csv);
  if (!in) throw std::runtime_error(metrics_csv.string() + ": cannot read the run's metrics");
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error(metrics_csv.string() + ": empty");
  const std::vector<std::string> header = split_fields(line);
  const std::size_t it_col = column(header, "iteration", metrics_csv);
  const std::size_t seed_col = column(header, "seed", metrics_csv);
  const std::size_t eval_col = column(header, "eval_return", metrics_csv);
  std::vector<CurvePoint> points;
  for (std::size_t line_no = 2; std::getline(in, line); ++line_no) {
    if (line.empty()) continue;
    const std::vector<std::string> f = split_fields(line);
    if (f.size() != header.size()) {
      throw std::runtime_error(metrics_csv.string() + " line " + std::to_string(line_no) + ": " +
                               std::to_string(f.size()) + " fields, the header has " +
                               std::to_string(header.size()));
    }
    if (f[eval_col].empty()) continue;  // a log row without an evaluation
    points.push_back({parse_number<std::uint64_t>(f[seed_col], metrics_csv, line_no, "seed"),
                      parse_number<std::int64_t>(f[it_col], metrics_csv, line_no, "iteration"),
                      parse_number<double>(f[eval_col], metrics_csv, line_no, "eval_return")});
  }
  return points;
}

double dataset_mean_return(const fs::path& dataset_dir) {
  const fs::path file = dataset_dir / "collection.json";
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": missing (written by gladius collect)");
  const nlohmann::json record = nlohmann::json::parse(in, nullptr, false);
  if (record.is_discarded() || !record.contains("mean_episode_return") ||
      !record["mean_episode_return"].is_number()) {
    throw std::runtime_error(file.string() + ": no mean_episode_return number");
  }
  return record["mean_episode_return"].get<double>();
}

RunSummary summarize_run(const RunCurves& curves, double dataset_mean, double threshold,
                         double wall_seconds) {
  // Per seed its evaluations in iteration order; per iteration the returns of all seeds.
  std::map<std::uint64_t, std::vector<std::pair<std::int64_t, double>>> by_seed;
  std::map<std::int64_t, std::vector<double>> by_iteration;
  for (const CurvePoint& p : curves.points) {
    by_seed[p.seed].emplace_back(p.iteration, p.eval_return);
    by_iteration[p.iteration].push_back(p.eval_return);
  }
  if (by_seed.empty()) {
    throw std::runtime_error(curves.env + "/" + curves.algo + " has no evaluation in its metrics");
  }
  RunSummary s;
  s.env = curves.env;
  s.algo = curves.algo;
  s.seeds = static_cast<int>(by_seed.size());
  s.dataset_mean_return = dataset_mean;
  s.solved_threshold = threshold;
  s.wall_seconds = wall_seconds;
  std::vector<double> finals;
  for (auto& [seed, evals] : by_seed) {
    std::sort(evals.begin(), evals.end());
    const std::size_t n = std::min<std::size_t>(evals.size(), kFinalEvaluations);
    double sum = 0;
    for (std::size_t i = evals.size() - n; i < evals.size(); ++i) sum += evals[i].second;
    finals.push_back(sum / static_cast<double>(n));
  }
  double mean = 0;
  for (double f : finals) mean += f;
  mean /= static_cast<double>(finals.size());
  double var = 0;
  for (double f : finals) var += (f - mean) * (f - mean);
  s.final_mean = mean;
  s.final_std = std::sqrt(var / static_cast<double>(finals.size()));
  bool first = true;
  for (const auto& [iteration, returns] : by_iteration) {
    double m = 0;
    for (double r : returns) m += r;
    m /= static_cast<double>(returns.size());
    if (first || m > s.best_mean) {
      s.best_mean = m;
      s.best_iteration = iteration;
    }
    first = false;
  }
  s.iterations = by_iteration.rbegin()->first;
  return s;
}

std::string format_curves_csv(const std::vector<RunCurves>& runs) {
  std::ostringstream s;
  s << "env,algo,seed,iteration,eval_return\n";
  for (const RunCurves& run : runs) {
    for (const CurvePoint& p : run.points) {
      s << run.env << ',' << run.algo << ',' << p.seed << ',' << p.iteration << ','
        << format_exact(p.eval_return) << '\n';
    }
  }
  return s.str();
}

std::string format_results_csv(const std::vector<RunSummary>& summaries) {
  std::ostringstream s;
  s << "env,algo,seeds,final_return_mean,final_return_std,best_mean_eval,"
       "best_mean_eval_iteration,dataset_mean_return,solved_threshold,solved,iterations,wall_s\n";
  for (const RunSummary& r : summaries) {
    s << r.env << ',' << r.algo << ',' << r.seeds << ',' << format_exact(r.final_mean) << ','
      << format_exact(r.final_std) << ',' << format_exact(r.best_mean) << ',' << r.best_iteration
      << ',' << format_exact(r.dataset_mean_return) << ',' << format_exact(r.solved_threshold)
      << ',' << (r.final_mean >= r.solved_threshold ? "yes" : "no") << ',' << r.iterations << ','
      << fixed(r.wall_seconds, 1) << '\n';
  }
  return s.str();
}

std::string format_results_markdown(const std::vector<RunSummary>& summaries,
                                    const std::string& settings) {
  std::ostringstream s;
  s << "# Off-GLADIUS, CQL and OptiDICE: the paper's Figure 1\n\n" << settings << "\n\n";
  s << "| env | algorithm | final return (mean ± std over seeds) | best mean evaluation | "
       "dataset mean return | solved threshold | iterations | wall time |\n"
    << "|---|---|---|---|---|---|---|---|\n";
  for (const RunSummary& r : summaries) {
    s << "| " << r.env << " | " << r.algo << " | "
      << (r.final_mean >= r.solved_threshold ? "**" : "") << md_number(r.final_mean, 1) << " ± "
      << fixed(r.final_std, 1) << (r.final_mean >= r.solved_threshold ? "**" : "")
      << " (n=" << r.seeds << ") | " << md_number(r.best_mean, 1) << " (iteration "
      << r.best_iteration << ") | " << md_number(r.dataset_mean_return, 1) << " | "
      << md_number(r.solved_threshold, 0) << " | " << r.iterations << " | "
      << format_duration(r.wall_seconds) << " |\n";
  }
  s << "\nFinal return: per seed the mean of its last " << kFinalEvaluations
    << " evaluations, then the mean and the population standard deviation over the seeds; "
       "bold where it reaches the solved threshold. Best mean evaluation: the largest mean "
       "over seeds of one evaluation. Dataset mean return: the mean episode return of the "
       "dataset (gladius collect). Wall time: the training run's, from its start to its end, "
       "while the other runs shared the machine.\n\n"
       "![learning curves](curves.png)\n";
  return s.str();
}

}  // namespace gladius::cli
