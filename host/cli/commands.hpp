// The `gladius` driver's subcommands. Each register_* adds one subcommand to the app; the
// callbacks throw std::exception with a user-facing message, which main() prints as one line.
#pragma once

#include <CLI/CLI.hpp>

namespace gladius::cli {

void register_train_command(CLI::App& app);
void register_q_command(CLI::App& app);
void register_tabular_command(CLI::App& app);
void register_eval_command(CLI::App& app);
void register_collect_command(CLI::App& app);
void register_ppo_command(CLI::App& app);
// Also registers sweep-merge.
void register_sweep_command(CLI::App& app);
// Runs ppo, collect and train as child processes of the same executable.
void register_reproduce_command(CLI::App& app);
// Writes a checkpoint's network as safetensors, ONNX or npz.
void register_export_command(CLI::App& app);

}  // namespace gladius::cli
