set(gladius_cpu_sources
  cpu/cpu_backend.cpp
)
