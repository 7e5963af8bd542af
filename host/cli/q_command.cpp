// gladius q: print Q(s,.), V(s) and pi(.|s) of a trained replica for observations from a CSV.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "gladius/backend.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/soft_bellman.hpp"
#include "gladius/trainer.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/csv_matrix.hpp"
#include "host/cli/number_options.hpp"
#include "host/cli/replica_checkpoint.hpp"

namespace gladius::cli {
namespace {

struct QOptions {
  std::string checkpoint, obs, reference, backend = "cpu";
  int replica = 0;
};

void run_q(const QOptions& o) {
  const ReplicaCheckpoint loaded = load_replica_checkpoint(o.checkpoint, o.replica);
  const Checkpoint& c = loaded.checkpoint;
  const NetworkState& acting = c.acting_network();
  const MlpLayout layout(acting.spec);
  const int actions = acting.spec.output_dim;
  const CsvMatrix obs = read_csv_matrix(o.obs, acting.spec.input_dim);
  CsvMatrix reference;
  if (!o.reference.empty()) {
    reference = read_csv_matrix(o.reference, actions);
    if (reference.rows != obs.rows) {
      throw std::invalid_argument("--reference " + o.reference + " has " +
                                  std::to_string(reference.rows) + " rows but --obs has " +
                                  std::to_string(obs.rows));
    }
  }
  std::unique_ptr<Backend> backend = make_backend(o.backend);
  const std::vector<float> params = acting.replica_params(o.replica);
  auto device_params = backend->allocate_array<float>(params.size());
  backend->copy_to_device(device_params.data(), params.data(), params.size() * sizeof(float));
  const std::vector<float> q =
      evaluate_mlp(*backend, layout, device_params.data(), obs.values, obs.rows);
  const float lambda = c.common().replicas.at(o.replica).lambda;

  std::cout << std::setprecision(7);
  for (int a = 0; a < actions; ++a) std::cout << "q" << a << ",";
  std::cout << "v";
  for (int a = 0; a < actions; ++a) std::cout << ",pi" << a;
  for (int a = 0; a < actions && !o.reference.empty(); ++a) std::cout << ",ref_q" << a;
  std::cout << "\n";
  double worst = 0;
  std::vector<float> pi(static_cast<std::size_t>(actions));
  for (int row = 0; row < obs.rows; ++row) {
    const float* qr = q.data() + static_cast<std::size_t>(row) * actions;
    const float v = soft_policy(qr, actions, lambda, pi.data());
    for (int a = 0; a < actions; ++a) std::cout << qr[a] << ",";
    std::cout << v;
    for (int a = 0; a < actions; ++a) std::cout << "," << pi[a];
    for (int a = 0; a < actions && !o.reference.empty(); ++a) {
      const float ref = reference.values[static_cast<std::size_t>(row) * actions + a];
      worst = std::max(worst, static_cast<double>(std::abs(qr[a] - ref)));
      std::cout << "," << ref;
    }
    std::cout << "\n";
  }
  if (!o.reference.empty()) {
    std::cerr << "max |q - ref_q| = " << worst << " over " << obs.rows * actions << " entries\n";
  }
}

}  // namespace

void register_q_command(CLI::App& app) {
  auto o = std::make_shared<QOptions>();
  CLI::App* cmd = app.add_subcommand("q", "Print Q(s,.), V(s) and pi(.|s) of a trained network");
  cmd->add_option("--checkpoint", o->checkpoint, "Checkpoint file, or a run folder (its latest)")
      ->required();
  cmd->add_option("--obs", o->obs, "CSV of observations, one per row")->required();
  add_number_option(cmd, "--replica", o->replica, "Which replica of the run");
  cmd->add_option("--reference", o->reference,
                  "CSV of reference Q values (one row per observation) to print beside");
  cmd->add_option("--backend", o->backend, "cpu or cuda")->check(CLI::IsMember({"cpu", "cuda"}));
  cmd->callback([o] { run_q(*o); });
}

}  // namespace gladius::cli
