# Environments (filled by the environments work): set gladius_envs_sources and, for
# dependencies such as Box2D, gladius_envs_libraries (linked PRIVATE into libgladius).
set(gladius_envs_sources)
set(gladius_envs_libraries)
