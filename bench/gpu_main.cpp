// main() of gladius_gpu_bench (Google Benchmark; pass --benchmark_format=json for tables).
#include <benchmark/benchmark.h>

BENCHMARK_MAIN();
