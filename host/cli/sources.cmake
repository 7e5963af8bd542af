# What `gladius train` runs (host/cli/train_run.hpp): a static library that the driver and the
# Python module (python/) both link, so that both train through the same code.
set(gladius_train_run_sources
  cli/train_command.cpp
  cli/training_loop.cpp
  cli/cli_parsing.cpp
  cli/run_folder.cpp
  cli/stop_signal.cpp
  cli/checkpoint_schedule.cpp
  cli/metrics_resume.cpp
  cli/divergence_check.cpp
  cli/run_record.cpp
  cli/run_checkpoint.cpp
  cli/replica_evaluation.cpp
  cli/invocation.cpp
)
set(gladius_cli_sources
  cli/main.cpp
  cli/export_command.cpp
  cli/csv_matrix.cpp
  cli/q_command.cpp
  cli/tabular_command.cpp
  cli/eval_command.cpp
  cli/collect_command.cpp
  cli/ppo_command.cpp
  cli/sweep_command.cpp
  cli/sweep_mpi.cpp
  cli/sweep_results.cpp
  cli/reproduce_command.cpp
  cli/reproduce_plan.cpp
  cli/reproduce_results.cpp
  cli/task_runner.cpp
  cli/child_process.cpp
  cli/progress_printer.cpp
  cli/curve_plotting.cpp
  cli/replica_checkpoint.cpp
)

# The plot script of `gladius reproduce`, kept as a Python file and compiled into the driver as
# a string (host/cli/plot_curves_script.hpp in the build tree); editing it re-runs CMake.
set(gladius_plot_script ${CMAKE_CURRENT_LIST_DIR}/plot_curves.py)
file(READ ${gladius_plot_script} gladius_plot_curves_py)
configure_file(${CMAKE_CURRENT_LIST_DIR}/plot_curves_script.hpp.in
               ${PROJECT_BINARY_DIR}/generated/host/cli/plot_curves_script.hpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${gladius_plot_script})
