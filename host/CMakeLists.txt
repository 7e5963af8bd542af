# libgladius (target gladius_lib, exported as gladius::gladius) and the `gladius` driver.
# Each folder lists its own sources in sources.cmake (set(gladius_<folder>_sources ...)).
include(core/sources.cmake)
include(cpu/sources.cmake)
include(data/sources.cmake)
include(envs/sources.cmake)
include(eval/sources.cmake)
include(export/sources.cmake)
if(GLADIUS_CUDA)
  include(cuda/sources.cmake)
endif()

add_library(gladius_lib
  ${gladius_core_sources} ${gladius_cpu_sources} ${gladius_data_sources} ${gladius_envs_sources}
  ${gladius_eval_sources} ${gladius_export_sources} ${gladius_cuda_sources})
add_library(gladius::gladius ALIAS gladius_lib)
set_target_properties(gladius_lib PROPERTIES OUTPUT_NAME gladius EXPORT_NAME gladius
                      VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(gladius_lib
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_features(gladius_lib PUBLIC cxx_std_20)
target_link_libraries(gladius_lib
  PRIVATE Eigen3::Eigen HDF5::HDF5 nlohmann_json::nlohmann_json cpptoml OpenMP::OpenMP_CXX
          ${gladius_envs_libraries})
if(GLADIUS_CUDA)
  target_compile_definitions(gladius_lib PRIVATE GLADIUS_HAVE_CUDA=1)
  target_link_libraries(gladius_lib PRIVATE gladius_kernels CUDA::cudart_static)
endif()
gladius_warnings(gladius_lib)

include(cli/sources.cmake)
add_library(gladius_train_run STATIC ${gladius_train_run_sources})
target_include_directories(gladius_train_run PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gladius_train_run PUBLIC gladius_lib CLI11::CLI11
                      PRIVATE nlohmann_json::nlohmann_json)
gladius_warnings(gladius_train_run)

add_executable(gladius_cli ${gladius_cli_sources})
set_target_properties(gladius_cli PROPERTIES OUTPUT_NAME gladius
                      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# The installed driver finds libgladius relative to itself ($ORIGIN/../lib for the default
# layout), so it runs from any prefix, and from a prefix moved elsewhere, without
# LD_LIBRARY_PATH.
include(GNUInstallDirs)
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(gladius_cli_rpath "${CMAKE_INSTALL_LIBDIR}")
else()
  file(RELATIVE_PATH gladius_bin_to_lib "/${CMAKE_INSTALL_BINDIR}" "/${CMAKE_INSTALL_LIBDIR}")
  set(gladius_cli_rpath "\$ORIGIN/${gladius_bin_to_lib}")
endif()
set_target_properties(gladius_cli PROPERTIES INSTALL_RPATH "${gladius_cli_rpath}")
target_include_directories(gladius_cli PRIVATE ${PROJECT_SOURCE_DIR}
                           ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(gladius_cli PRIVATE gladius_train_run gladius_lib CLI11::CLI11
                      nlohmann_json::nlohmann_json)
if(GLADIUS_MPI)
  target_compile_definitions(gladius_cli PRIVATE GLADIUS_HAVE_MPI=1)
  target_link_libraries(gladius_cli PRIVATE MPI::MPI_CXX)
endif()
gladius_warnings(gladius_cli)
