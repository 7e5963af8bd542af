# CUDA device code and launchers, compiled for CMAKE_CUDA_ARCHITECTURES (90 by default) into an
# object library that libgladius absorbs.
add_library(gladius_kernels OBJECT
  kernels_placeholder.cu
)
target_include_directories(gladius_kernels PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR})
set_target_properties(gladius_kernels PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(gladius_kernels PRIVATE CUDA::cudart_static)
gladius_warnings(gladius_kernels)
