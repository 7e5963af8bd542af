set(gladius_cli_sources
  cli/main.cpp
  cli/cli_parsing.cpp
  cli/csv_matrix.cpp
  cli/train_command.cpp
  cli/q_command.cpp
  cli/tabular_command.cpp
)
