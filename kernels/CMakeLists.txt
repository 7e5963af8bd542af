# CUDA device code and launchers, compiled for CMAKE_CUDA_ARCHITECTURES (90 by default) into an
# object library that libgladius absorbs. kernels.hpp declares the launchers host/cuda calls.
add_library(gladius_kernels OBJECT
  multiprocessor_count.cu
  mlp_forward.cu
  mlp_backward.cu
  ascent_gradient.cu
  soft_bellman.cu
  cql.cu
  behavior_cloning.cu
  optidice.cu
  adam.cu
  sample_gather.cu
  counter.cu
)
target_include_directories(gladius_kernels PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR})
set_target_properties(gladius_kernels PROPERTIES POSITION_INDEPENDENT_CODE ON)
# -Xptxas=-v: registers, shared memory and spills of every kernel in the build log.
target_compile_options(gladius_kernels PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:-Xptxas=-v>)
target_link_libraries(gladius_kernels PRIVATE CUDA::cudart_static)
gladius_warnings(gladius_kernels)
