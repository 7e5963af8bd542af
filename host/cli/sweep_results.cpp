#include "host/cli/sweep_results.hpp"

#include <charconv>
#include <cstdint>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "host/core/atomic_file.hpp"
#include "host/core/input_file.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kHeader =
    "id,name,algo,env,seed,lr_q,lr_xi,lambda,cql_alpha,iterations,final_eval_return,"
    "best_eval_return,final_descent_loss,curve";

std::string optional_float(const std::optional<float>& v) {
  return v ? format_float(*v) : "";
}
std::string optional_double(const std::optional<double>& v) {
  return v ? format_exact(*v) : "";
}

// Run names hold commas; CSV quotes them (RFC 4180: a quote inside is doubled).
std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// The id of a data row: its first field, digits only.
std::size_t row_id(const std::string& line, const fs::path& file, std::size_t line_no) {
  std::size_t id = 0;
  const auto comma = line.find(',');
  const auto r = std::from_chars(line.data(), line.data() + comma, id);
  if (comma == std::string::npos || r.ec != std::errc{} || r.ptr != line.data() + comma) {
    throw std::runtime_error(file.string() + " line " + std::to_string(line_no) +
                             ": does not start with a run id");
  }
  return id;
}

}  // namespace

std::string format_exact(double value) {
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof buf, value);
  return std::string(buf, r.ptr);
}

std::string format_results_table(const std::vector<SweepResult>& results) {
  std::ostringstream s;
  s << kHeader << '\n';
  for (const SweepResult& r : results) {
    s << r.run.id << ',' << quoted(r.run.name) << ',' << algo_name(r.run.algo) << ',' << r.env
      << ',' << r.run.seed << ',' << format_float(r.run.lr_q) << ','
      << optional_float(r.run.lr_xi_used) << ',' << optional_float(r.run.lambda_used) << ','
      << optional_float(r.run.cql_alpha) << ',' << r.iterations << ','
      << optional_double(r.final_eval_return) << ',' << optional_double(r.best_eval_return) << ','
      << format_exact(r.final_descent_loss) << ',' << r.curve << '\n';
  }
  return s.str();
}

std::string results_file_name(std::optional<std::pair<std::size_t, std::size_t>> shard) {
  if (!shard) return "results.csv";
  return "results-shard-" + std::to_string(shard->first) + "-of-" + std::to_string(shard->second) +
         ".csv";
}

std::size_t merge_shard_tables(const fs::path& dir) {
  if (!fs::is_directory(dir)) {
    throw std::runtime_error("--out " + dir.string() + ": no such sweep folder");
  }
  static const std::regex kShard(R"(results-shard-(\d+)-of-(\d+)\.csv)");
  std::map<std::size_t, std::map<std::size_t, fs::path>> by_count;  // N -> i -> file
  for (const auto& entry : fs::directory_iterator(dir)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (!std::regex_match(name, m, kShard)) continue;
    std::size_t index = 0, count = 0;
    const std::string i = m[1].str(), n = m[2].str();
    if (std::from_chars(i.data(), i.data() + i.size(), index).ec != std::errc() ||
        std::from_chars(n.data(), n.data() + n.size(), count).ec != std::errc()) {
      throw std::runtime_error(entry.path().string() +
                               ": its shard numbers do not fit 64 bits; rename or remove it");
    }
    by_count[count][index] = entry.path();
  }
  if (by_count.empty()) {
    throw std::runtime_error(dir.string() +
                             " holds no results-shard-i-of-N.csv; run gladius sweep --shard first");
  }
  if (by_count.size() > 1) {
    throw std::runtime_error(
        dir.string() + " mixes shard tables of " + std::to_string(by_count.begin()->first) +
        " and " + std::to_string(std::next(by_count.begin())->first) + " shards; remove one set");
  }
  const auto& [count, files] = *by_count.begin();
  for (std::size_t i = 0; i < count; ++i) {
    if (!files.count(i)) {
      throw std::runtime_error(dir.string() + ": shard " + std::to_string(i) + "/" +
                               std::to_string(count) + " is missing (no " +
                               results_file_name(std::pair{i, count}) + ")");
    }
  }
  std::map<std::size_t, std::pair<std::string, fs::path>> rows;  // id -> (line, file)
  for (const auto& [i, file] : files) {
    // A results table is a few lines per run; the check also refuses a FIFO by name.
    std::istringstream in(read_input_file(file, "sweep results table", std::uintmax_t{1} << 30));
    std::string line;
    if (!std::getline(in, line) || line != kHeader) {
      throw std::runtime_error(file.string() + ": not a sweep results table (header differs)");
    }
    for (std::size_t line_no = 2; std::getline(in, line); ++line_no) {
      if (line.empty()) continue;
      const std::size_t id = row_id(line, file, line_no);
      auto [it, fresh] = rows.try_emplace(id, line, file);
      if (!fresh) {
        throw std::runtime_error("run id " + std::to_string(id) + " appears in both " +
                                 it->second.second.string() + " and " + file.string());
      }
    }
  }
  std::size_t expected = 0;
  for (const auto& [id, row] : rows) {
    if (id != expected) {
      throw std::runtime_error("run id " + std::to_string(expected) +
                               " is missing from the shard tables in " + dir.string());
    }
    ++expected;
  }
  std::string text = std::string(kHeader) + "\n";
  for (const auto& [id, row] : rows) text += row.first + "\n";
  write_file_atomically(dir / "results.csv", text);
  return rows.size();
}

}  // namespace gladius::cli
