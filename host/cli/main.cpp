// gladius: train Off-GLADIUS on offline datasets, inspect learned Q-functions.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <new>

#include "gladius/version.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/invocation.hpp"
#include "host/cli/stop_signal.hpp"
#include "host/data/hdf5_exit.hpp"

int main(int argc, char** argv) {
  // The driver closes every HDF5 file it writes; HDF5's own exit hook would only add noise.
  gladius::data_detail::skip_hdf5_exit_cleanup();
  gladius::cli::record_invocation(argc, argv);
  CLI::App app{"gladius " GLADIUS_VERSION_STRING
               ": Off-GLADIUS offline reinforcement learning on GPU and CPU"};
  app.set_version_flag("--version", GLADIUS_VERSION_STRING);
  app.require_subcommand(1);
  gladius::cli::register_train_command(app);
  gladius::cli::register_q_command(app);
  gladius::cli::register_tabular_command(app);
  gladius::cli::register_eval_command(app);
  gladius::cli::register_collect_command(app);
  gladius::cli::register_ppo_command(app);
  gladius::cli::register_sweep_command(app);
  gladius::cli::register_reproduce_command(app);
  gladius::cli::register_export_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, like every other error of the driver.
    std::cerr << "gladius: error: " << e.what() << " (see 'gladius --help')\n";
    return e.get_exit_code() != 0 ? e.get_exit_code() : 2;
  } catch (const gladius::cli::StoppedBySignal& e) {
    // Not an error: the run stopped as asked, with a checkpoint to resume from.
    std::cout.flush();
    std::cerr << "gladius: " << e.what() << "\n";
    return e.exit_code();
  } catch (const std::bad_alloc&) {
    // The readers turn their own allocation failures into messages naming the file; this is
    // what is left: a run whose settings need more memory than the machine has.
    std::cerr << "gladius: error: out of memory: the dataset, batch, network or number of "
                 "replicas needs more memory than is available\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "gladius: error: " << e.what() << "\n";
    return 1;
  }
  // Tables written to stdout (`gladius q`, `gladius eval`) are output too: a full disk or a
  // closed pipe behind them is an error, not a success with a cut table.
  std::cout.flush();
  if (!std::cout) {
    std::cerr << "gladius: error: writing to standard output failed (is the disk full?)\n";
    return 1;
  }
  return 0;
}
