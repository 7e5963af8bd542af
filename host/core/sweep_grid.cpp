#include "host/core/sweep_grid.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <tuple>

#include "gladius/mlp.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/trainer.hpp"
#include "host/core/toml_file.hpp"
#include "host/core/toml_values.hpp"

namespace gladius {
namespace {

[[noreturn]] void fail(const std::string& where, const std::string& key, const std::string& what) {
  throw std::invalid_argument(where + ": key '" + key + "' " + what);
}

// A grid expanding to more runs than this is a typo (seeds = 1000000000) rather than a plan:
// refused before any run is built.
constexpr std::uint64_t kMaxRuns = std::uint64_t{1} << 20;

// A positive finite number or a non-empty list of them.
std::vector<float> read_positive_list(const TomlTable& root, const std::string& key) {
  const std::vector<float> out =
      root.real_or_list(key, "a positive number or a list of them, e.g. [3e-4, 1e-3]");
  for (float v : out) {
    if (!(v > 0)) {
      fail(root.where(), key,
           "holds " + std::to_string(v) + "; every value must be positive and finite");
    }
  }
  return out;
}

std::int64_t read_positive_int(const TomlTable& root, const std::string& key) {
  const auto v = root.table().get_as<std::int64_t>(key);
  if (!v) fail(root.where(), key, "must be an integer, found " + root.kind(key));
  if (*v < 1) fail(root.where(), key, "must be at least 1 (got " + std::to_string(*v) + ")");
  return *v;
}

int read_positive_int32(const TomlTable& root, const std::string& key, int max) {
  (void)read_positive_int(root, key);  // the type and the lower bound, with their messages
  return root.integer<int>(key, 1, max);
}

std::vector<Algo> read_algos(const TomlTable& root) {
  const std::string& where = root.where();
  const cpptoml::table& table = root.table();
  std::vector<std::string> names;
  if (auto one = table.get_as<std::string>("algo")) {
    names.push_back(*one);
  } else if (auto list = table.get_array_of<std::string>("algo")) {
    names = *list;
    if (names.empty()) fail(where, "algo", "is an empty list; give at least one algorithm");
  } else {
    fail(where, "algo", "must be " + algo_choices() + " or a list of them");
  }
  std::vector<Algo> algos;
  for (const std::string& name : names) {
    Algo algo{};
    try {
      algo = parse_algo(name);
    } catch (const std::invalid_argument&) {
      fail(where, "algo", "holds '" + name + "'; expected " + algo_choices());
    }
    if (std::find(algos.begin(), algos.end(), algo) != algos.end()) {
      fail(where, "algo", "lists '" + name + "' twice");
    }
    algos.push_back(algo);
  }
  return algos;
}

std::vector<std::uint64_t> read_seeds(const TomlTable& root) {
  const std::string& where = root.where();
  const cpptoml::table& table = root.table();
  std::vector<std::uint64_t> seeds;
  if (auto count = table.get_as<std::int64_t>("seeds")) {
    if (*count < 1) fail(where, "seeds", "must be at least 1 (a count) or a list of seeds");
    if (static_cast<std::uint64_t>(*count) > kMaxRuns) {
      fail(where, "seeds",
           "= " + std::to_string(*count) + " is more seeds than a sweep may run (at most " +
               std::to_string(kMaxRuns) + ")");
    }
    for (std::int64_t s = 0; s < *count; ++s) seeds.push_back(static_cast<std::uint64_t>(s));
  } else if (auto list = table.get_array_of<std::int64_t>("seeds")) {
    if (list->empty()) fail(where, "seeds", "is an empty list; give at least one seed");
    std::set<std::int64_t> seen;
    for (std::int64_t s : *list) {
      if (s < 0) fail(where, "seeds", "holds " + std::to_string(s) + "; seeds are non-negative");
      if (!seen.insert(s).second) fail(where, "seeds", "lists " + std::to_string(s) + " twice");
      seeds.push_back(static_cast<std::uint64_t>(s));
    }
  } else {
    fail(where, "seeds", "must be a count (e.g. 3 for seeds 0, 1, 2) or a list of seeds");
  }
  return seeds;
}

std::vector<SweepDataset> read_datasets(const TomlTable& root, const std::filesystem::path& base) {
  const std::string& where = root.where();
  auto tables = root.table().get_table_array("dataset");
  if (!tables) {
    fail(where, "dataset",
         "must be [[dataset]] tables, each with env = \"CartPole-v1\" (or \"none\") and path");
  }
  std::vector<SweepDataset> out;
  std::set<std::string> labels;
  for (const auto& t : *tables) {
    const TomlTable entry(t, where + " [[dataset]] " + std::to_string(out.size()));
    for (const auto& [key, value] : *t) {
      if (key != "env" && key != "path" && key != "name") {
        fail(where, "dataset." + key, "is unknown (a [[dataset]] has env, path and name)");
      }
    }
    if (!t->contains("env")) fail(where, "dataset.env", "must be an environment id or \"none\"");
    if (!t->contains("path")) fail(where, "dataset.path", "must be a Minari dataset's path");
    const std::string env = entry.string("env");
    const std::string path = entry.string("path");
    if (env.empty()) fail(where, "dataset.env", "must be an environment id or \"none\"");
    if (path.empty()) fail(where, "dataset.path", "must be a Minari dataset's path");
    SweepDataset d;
    d.env = env;
    const std::filesystem::path p = path;
    d.path = (p.is_relative() ? base / p : p).string();
    d.given = path;
    d.label = t->contains("name") ? entry.string("name") : env;
    if (d.label.empty() || d.label.find_first_of(",/\n") != std::string::npos) {
      fail(where, "dataset.name",
           "'" + d.label + "' must be non-empty without ',' '/' or newlines");
    }
    if (!labels.insert(d.label).second) {
      fail(where, "dataset",
           "has two entries labelled '" + d.label + "'; give one of them name = \"...\"");
    }
    out.push_back(d);
  }
  if (out.empty()) fail(where, "dataset", "has no entries");
  return out;
}

// An upper bound of expand_sweep's run count (every list multiplied, whatever the algorithm
// reads), computed without overflow.
std::uint64_t most_runs(const SweepGrid& g) {
  std::uint64_t runs = 1;
  for (std::size_t n :
       {g.datasets.size(), g.algos.size(), std::max<std::size_t>(g.cql_alpha.size(), 1),
        std::max<std::size_t>(g.lr_q.size(), 1), std::max<std::size_t>(g.lr_xi.size(), 1),
        std::max<std::size_t>(g.lambda.size(), 1), g.seeds.size()}) {
    if (__builtin_mul_overflow(runs, static_cast<std::uint64_t>(n), &runs)) return UINT64_MAX;
  }
  return runs;
}

}  // namespace

SweepGrid load_sweep_grid(const std::filesystem::path& file) {
  const std::string where = file.string();
  const TomlTable root(read_toml_file(file, "sweep grid"), where);
  static const std::set<std::string> kKnown = {
      "algo",  "dataset",  "lr_q",   "lr_xi",      "lambda",     "cql_alpha",     "seeds",
      "batch", "xi_steps", "hidden", "iterations", "eval_every", "eval_episodes", "log_every"};
  for (const auto& [key, value] : root.table()) {
    if (!kKnown.count(key)) {
      throw std::invalid_argument(
          where + ": unknown key '" + key +
          "' (known: algo, [[dataset]], lr_q, lr_xi, lambda, cql_alpha, seeds, batch, "
          "xi_steps, hidden, iterations, eval_every, eval_episodes, log_every)");
    }
  }
  SweepGrid g;
  g.algos = read_algos(root);
  g.datasets = read_datasets(root, file.parent_path());
  for (auto [key, list] : {std::pair{"lr_q", &g.lr_q}, std::pair{"lr_xi", &g.lr_xi},
                           std::pair{"lambda", &g.lambda}, std::pair{"cql_alpha", &g.cql_alpha}}) {
    if (root.has(key)) *list = read_positive_list(root, key);
  }
  if (root.has("cql_alpha") &&
      std::find(g.algos.begin(), g.algos.end(), Algo::kCql) == g.algos.end()) {
    fail(where, "cql_alpha", "needs algo to include cql");
  }
  if (root.has("seeds")) g.seeds = read_seeds(root);
  if (root.has("iterations")) {
    g.iterations = read_positive_int(root, "iterations");
    (void)root.integer<std::int64_t>("iterations", 1, TrainerConfig::kMaxIterations);
  }
  if (root.has("log_every")) g.log_every = read_positive_int(root, "log_every");
  if (root.has("eval_every")) g.eval_every = read_positive_int(root, "eval_every");
  if (root.has("batch")) g.batch = read_positive_int32(root, "batch", TrainerConfig::kMaxBatch);
  if (root.has("xi_steps")) {
    g.xi_steps = read_positive_int32(root, "xi_steps", OffGladiusConfig::kMaxXiSteps);
  }
  if (root.has("eval_episodes")) {
    g.eval_episodes = read_positive_int32(root, "eval_episodes", 1 << 30);
  }
  if (root.has("hidden")) {
    if (!root.table().get_array_of<std::int64_t>("hidden")) {
      fail(where, "hidden", "must be a list of layer widths, e.g. [128, 128] ([] linear)");
    }
    g.hidden = root.integer_list<int>("hidden", 1, MlpSpec::kMaxWidth,
                                      "a list of layer widths, e.g. [128, 128] ([] linear)");
  }
  if (const std::uint64_t runs = most_runs(g); runs > kMaxRuns) {
    throw std::invalid_argument(
        where + ": the grid expands to " +
        (runs == UINT64_MAX ? std::string("more than 2^64") : std::to_string(runs)) +
        " runs; a sweep may have at most " + std::to_string(kMaxRuns) +
        " (split it into several grids)");
  }
  return g;
}

std::string format_float(float value) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, value);
  return std::string(buf, r.ptr);
}

std::vector<SweepRun> expand_sweep(const SweepGrid& grid) {
  std::vector<SweepRun> runs;
  for (std::size_t d = 0; d < grid.datasets.size(); ++d) {
    const std::string& env = grid.datasets[d].env;
    for (const Algo algo : grid.algos) {
      const AlgoConfig defaults = default_algo_config(algo, env);
      const ReplicaConfig base = common_config(defaults).replicas.front();
      const bool cql = algo == Algo::kCql;
      const bool lr_xi_read = reads_lr_xi(algo), lambda_read = trains_with_lambda(algo);
      std::vector<std::optional<float>> alphas = {std::nullopt};
      if (cql) {
        alphas.clear();
        if (grid.cql_alpha.empty()) alphas.push_back(std::get<CqlConfig>(defaults).alpha);
        for (float a : grid.cql_alpha) alphas.push_back(a);
      }
      auto or_default = [](const std::vector<float>& list, float fallback) {
        return list.empty() ? std::vector<float>{fallback} : list;
      };
      const auto lr_q = or_default(grid.lr_q, base.lr_q);
      const auto lr_xi =
          lr_xi_read ? or_default(grid.lr_xi, base.lr_xi) : std::vector<float>{base.lr_xi};
      const auto lambda =
          lambda_read ? or_default(grid.lambda, base.lambda) : std::vector<float>{base.lambda};
      for (const auto& alpha : alphas)
        for (float q : lr_q)
          for (float x : lr_xi)
            for (float l : lambda)
              for (std::uint64_t seed : grid.seeds) {
                SweepRun r;
                r.id = runs.size();
                r.dataset = d;
                r.algo = algo;
                r.lr_q = q;
                r.lr_xi = x;
                r.lambda = l;
                if (lr_xi_read) r.lr_xi_used = x;
                if (lambda_read) r.lambda_used = l;
                r.cql_alpha = alpha;
                r.seed = seed;
                r.name = grid.datasets[d].label + "/" + std::string(algo_name(algo)) + "/";
                if (alpha) r.name += "cql_alpha=" + format_float(*alpha) + ",";
                r.name += "lr_q=" + format_float(q);
                if (r.lr_xi_used) r.name += ",lr_xi=" + format_float(x);
                if (r.lambda_used) r.name += ",lambda=" + format_float(l);
                r.name += ",seed=" + std::to_string(seed);
                runs.push_back(std::move(r));
              }
    }
  }
  return runs;
}

std::vector<SweepRun> shard_runs(const std::vector<SweepRun>& runs, std::size_t index,
                                 std::size_t count) {
  if (count == 0 || index >= count) {
    throw std::invalid_argument("shard " + std::to_string(index) + "/" + std::to_string(count) +
                                " is invalid: need 0 <= i < N");
  }
  std::vector<SweepRun> out;
  for (const SweepRun& r : runs) {
    if (r.id % count == index) out.push_back(r);
  }
  return out;
}

std::pair<std::size_t, std::size_t> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto number = [&](std::string_view s, std::size_t& out) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc{} && r.ptr == s.data() + s.size() && !s.empty();
  };
  std::size_t i = 0, n = 0;
  const std::string_view all = text;
  if (slash == std::string::npos || !number(all.substr(0, slash), i) ||
      !number(all.substr(slash + 1), n) || n == 0 || i >= n) {
    throw std::invalid_argument("--shard " + text +
                                ": expected i/N with 0 <= i < N, e.g. 0/8 (Slurm: "
                                "$SLURM_ARRAY_TASK_ID/8)");
  }
  return {i, n};
}

std::vector<std::vector<SweepRun>> pack_runs(const std::vector<SweepRun>& runs) {
  using Key = std::tuple<std::size_t, Algo, std::optional<float>>;
  std::map<Key, std::size_t> index;
  std::vector<std::vector<SweepRun>> groups;
  for (const SweepRun& r : runs) {
    const Key key{r.dataset, r.algo, r.cql_alpha};
    auto [it, fresh] = index.try_emplace(key, groups.size());
    if (fresh) groups.emplace_back();
    groups[it->second].push_back(r);
  }
  return groups;
}

}  // namespace gladius
