include(GoogleTest)

# CPU suites: one binary per folder tests/cpu/<area>/ (gladius_<area>_tests) from its test_*.cpp;
# they always run.
file(GLOB gladius_cpu_test_areas LIST_DIRECTORIES true CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/cpu/*)
foreach(area_dir IN LISTS gladius_cpu_test_areas)
  if(NOT IS_DIRECTORY ${area_dir})
    continue()
  endif()
  get_filename_component(area ${area_dir} NAME)
  file(GLOB area_sources CONFIGURE_DEPENDS ${area_dir}/test_*.cpp)
  if(NOT area_sources)
    continue()
  endif()
  set(target gladius_${area}_tests)
  add_executable(${target} ${area_sources})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE gladius_lib GTest::gtest_main Eigen3::Eigen
                        HDF5::HDF5 nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
  target_compile_definitions(${target} PRIVATE
    GLADIUS_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    GLADIUS_CLI_PATH="$<TARGET_FILE:gladius_cli>")
  add_dependencies(${target} gladius_cli)
  gladius_warnings(${target})
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 120
                       PROPERTIES TIMEOUT 600 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endforeach()

# GPU suite: tests/gpu/test_*.cpp; each test skips, saying so, when no GPU is usable.
if(GLADIUS_CUDA)
  file(GLOB gladius_gpu_test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gpu/test_*.cpp)
  if(gladius_gpu_test_sources)
    add_executable(gladius_gpu_tests ${gladius_gpu_test_sources})
    target_include_directories(gladius_gpu_tests PRIVATE ${PROJECT_SOURCE_DIR})
    target_link_libraries(gladius_gpu_tests PRIVATE gladius_lib GTest::gtest_main Eigen3::Eigen)
    gladius_warnings(gladius_gpu_tests)
    # A GPU test that skipped (no GPU) is reported by ctest as skipped, never as passed.
    gtest_discover_tests(gladius_gpu_tests DISCOVERY_TIMEOUT 120
                         PROPERTIES TIMEOUT 600 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
  endif()
endif()

# The installed package works from another project: install into a scratch prefix, then
# configure, build and run tests/consumer against it.
add_test(NAME package_consumer
         COMMAND ${CMAKE_COMMAND}
                 -DGLADIUS_BUILD_DIR=${PROJECT_BINARY_DIR}
                 -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DSCRATCH_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_scratch
                 -DGLADIUS_CUDA=${GLADIUS_CUDA}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(package_consumer PROPERTIES TIMEOUT 600)

# The installed `gladius` runs from any prefix: install, move the prefix, run it there.
add_test(NAME installed_cli
         COMMAND ${CMAKE_COMMAND}
                 -DGLADIUS_BUILD_DIR=${PROJECT_BINARY_DIR}
                 -DSCRATCH_DIR=${CMAKE_CURRENT_BINARY_DIR}/installed_cli_scratch
                 -DGLADIUS_VERSION=${PROJECT_VERSION}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_installed_cli_test.cmake)
set_tests_properties(installed_cli PROPERTIES TIMEOUT 300)

# `gladius sweep --mpi` under mpirun -np 2 on the CPU gives the same table as one process.
if(GLADIUS_MPI)
  add_test(NAME sweep_mpi_two_ranks
           COMMAND ${CMAKE_COMMAND}
                   -DGLADIUS=$<TARGET_FILE:gladius_cli>
                   -DMPIEXEC=${MPIEXEC_EXECUTABLE}
                   -DSCRATCH_DIR=${CMAKE_CURRENT_BINARY_DIR}/sweep_mpi_scratch
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cpu/sweep/run_mpi_sweep_test.cmake)
  set_tests_properties(sweep_mpi_two_ranks PROPERTIES TIMEOUT 300)
endif()
