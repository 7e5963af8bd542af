// gladius export: one replica's network of a checkpoint as safetensors, ONNX or npz, so that a
// trained Q network runs outside gladius (DESIGN.md section 7). The file is written through a
// temporary and a rename, so a failure leaves no partial file.
#include <charconv>
#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "gladius/checkpoint.hpp"
#include "gladius/network_export.hpp"
#include "gladius/trainer.hpp"
#include "gladius/version.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/number_options.hpp"
#include "host/core/atomic_file.hpp"

namespace gladius::cli {
namespace {

namespace fs = std::filesystem;

struct ExportOptions {
  std::string checkpoint, format, out, network;
  int replica = 0;
  bool force = false;
};

// The float's shortest round-trip decimal, so the metadata says exactly what the run used.
std::string float_text(float v) {
  char text[32];
  const auto printed = std::to_chars(text, text + sizeof text, v);
  return std::string(text, printed.ptr);
}

void run_export(const ExportOptions& o) {
  if (o.format != "safetensors" && o.format != "onnx" && o.format != "npz") {
    throw std::invalid_argument("--format " + o.format +
                                " is unknown; use safetensors, onnx or npz");
  }
  std::error_code ec;
  const fs::path out = o.out;
  if (fs::is_directory(out, ec)) {
    throw std::invalid_argument("--out " + o.out + " is a folder; name the file to write");
  }
  if (fs::exists(out, ec) && !o.force) {
    throw std::invalid_argument(
        "--out " + o.out + " already exists; choose another name or pass --force to replace it");
  }
  const fs::path file = resolve_checkpoint(o.checkpoint);
  const Checkpoint c = load_checkpoint(file);
  if (o.replica < 0 || o.replica >= c.replicas()) {
    throw std::invalid_argument("--replica " + std::to_string(o.replica) +
                                " is out of range: " + file.string() + " holds replicas 0.." +
                                std::to_string(c.replicas() - 1));
  }
  const NetworkState* network = &c.acting_network();
  if (!o.network.empty()) {
    network = c.state.find_network(o.network);
    if (network == nullptr) {
      throw std::invalid_argument("--network " + o.network + ": " + file.string() + " (" +
                                  std::string(algo_name(c.algo())) + ") holds the networks " +
                                  c.state.network_names());
    }
  }
  const std::vector<ExportedTensor> tensors =
      sequential_tensors(network->spec, network->replica_params(o.replica));
  const ReplicaConfig& replica = c.common().replicas.at(static_cast<std::size_t>(o.replica));
  // What a reader needs to use the network as gladius does: V = lambda logsumexp(Q / lambda).
  const ExportMetadata metadata = {{"gladius_version", GLADIUS_VERSION_STRING},
                                   {"algo", std::string(algo_name(c.algo()))},
                                   {"network", network->name},
                                   {"spec", network->spec.describe()},
                                   {"replica", std::to_string(o.replica)},
                                   {"seed", std::to_string(replica.seed)},
                                   {"lambda", float_text(replica.lambda)},
                                   {"iteration", std::to_string(c.iteration())},
                                   {"checkpoint", file.filename().string()}};
  std::string bytes;
  if (o.format == "safetensors") {
    bytes = safetensors_bytes(tensors, metadata);
  } else if (o.format == "npz") {
    bytes = npz_bytes(tensors);
  } else {
    bytes = onnx_bytes(network->spec, tensors, metadata, GLADIUS_VERSION_STRING);
  }
  write_file_atomically(out, bytes);
  std::cout << "wrote " << out.string() << ": " << o.format << ", network " << network->name << " ("
            << network->spec.describe() << ") of replica " << o.replica << " at iteration "
            << c.iteration() << "\n";
}

}  // namespace

void register_export_command(CLI::App& app) {
  auto o = std::make_shared<ExportOptions>();
  CLI::App* cmd = app.add_subcommand(
      "export", "Write a checkpoint's network as safetensors, ONNX or npz for other tools");
  cmd->add_option("--checkpoint", o->checkpoint, "Checkpoint file, or a run folder (its latest)")
      ->required();
  cmd->add_option("--format", o->format, "safetensors, onnx or npz")->required();
  cmd->add_option("--out", o->out, "File to write")->required();
  add_number_option(cmd, "--replica", o->replica, "Which replica of the run (default 0)");
  cmd->add_option(
      "--network", o->network,
      "Which network, as the checkpoint's algorithm names them: q, xi, q_average, "
      "q_sum, behavior, target, policy, nu or w (default: the acting one: q, q_average with "
      "--average-q, OptiDICE's policy)");
  cmd->add_flag("--force", o->force, "Replace --out if it exists");
  cmd->callback([o] { run_export(*o); });
}

}  // namespace gladius::cli
