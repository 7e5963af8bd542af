// Helpers shared by the evaluation tests: scratch folders, hand-built checkpoints, running the
// gladius binary.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "gladius/checkpoint.hpp"
#include "gladius/mlp.hpp"

namespace gladius::test {

// A fresh, empty folder per test.
inline std::filesystem::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) /
                                    ("gladius_eval_" + std::string(info->test_suite_name()) + "_" +
                                     info->name() + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// A one-replica checkpoint whose Q network is the linear model Q(s) = W s + b (W: actions x
// obs_dim, row-major); xi is the same shape, zero.
inline Checkpoint linear_q_checkpoint(int obs_dim, int actions, const std::vector<float>& w,
                                      const std::vector<float>& b) {
  Checkpoint c;
  OffGladiusConfig config;
  config.hidden = {};
  config.replicas = {ReplicaConfig{}};
  c.config = config;
  c.state.iteration = 7;
  c.state.replicas = 1;
  const MlpSpec spec{obs_dim, {}, actions};
  const MlpLayout layout(spec);
  NetworkState q;
  q.name = "q";
  q.spec = spec;
  q.adam_step = 7;
  q.params.assign(layout.stride(), 0.0f);
  const LayerSlice& layer = layout.layers().front();
  std::copy(w.begin(), w.end(),
            q.params.begin() + static_cast<std::ptrdiff_t>(layer.weight_offset));
  std::copy(b.begin(), b.end(), q.params.begin() + static_cast<std::ptrdiff_t>(layer.bias_offset));
  q.adam_m.assign(layout.stride(), 0.0f);
  q.adam_v.assign(layout.stride(), 0.0f);
  NetworkState xi = q;
  xi.name = "xi";
  xi.adam_step = 7 * config.xi_steps;
  xi.params.assign(layout.stride(), 0.0f);
  c.state.networks = {q, xi};
  return c;
}

struct CliResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

inline std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Runs `gladius ARGS` with stdout and stderr captured in files of `dir`.
inline CliResult run_cli(const std::string& args, const std::filesystem::path& dir) {
  const auto out = dir / "cli_stdout.txt";
  const auto err = dir / "cli_stderr.txt";
  const std::string command = std::string("'") + GLADIUS_CLI_PATH + "' " + args + " > '" +
                              out.string() + "' 2> '" + err.string() + "'";
  const int status = std::system(command.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

inline int count_lines(const std::string& text) {
  int n = 0;
  for (char ch : text) n += ch == '\n';
  return n;
}

}  // namespace gladius::test
