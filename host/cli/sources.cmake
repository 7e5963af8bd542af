set(gladius_cli_sources
  cli/main.cpp
)
