# Google Benchmark microbenchmarks: bench/cpu_*.cpp always, bench/gpu_*.cpp with CUDA.
file(GLOB gladius_cpu_bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpu_*.cpp)
if(gladius_cpu_bench_sources)
  add_executable(gladius_cpu_bench ${gladius_cpu_bench_sources})
  target_include_directories(gladius_cpu_bench PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(gladius_cpu_bench PRIVATE gladius_lib benchmark::benchmark Eigen3::Eigen
                        OpenMP::OpenMP_CXX)
  gladius_warnings(gladius_cpu_bench)
endif()
if(GLADIUS_CUDA)
  file(GLOB gladius_gpu_bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gpu_*.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/gpu_*.cu)
  if(gladius_gpu_bench_sources)
    add_executable(gladius_gpu_bench ${gladius_gpu_bench_sources})
    target_include_directories(gladius_gpu_bench PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(gladius_gpu_bench PRIVATE gladius_lib benchmark::benchmark
                          CUDA::cudart_static)
    gladius_warnings(gladius_gpu_bench)
  endif()
endif()
