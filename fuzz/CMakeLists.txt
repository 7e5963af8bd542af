# libFuzzer targets for the readers of files gladius takes from users (GLADIUS_FUZZ=ON; the
# top-level CMakeLists instruments every target, libgladius included, with ASan + UBSan and
# libFuzzer's coverage). .ci/run-fuzz builds and runs them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "GLADIUS_FUZZ needs clang for libFuzzer: configure with "
                      "-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14")
endif()

function(gladius_fuzzer name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE gladius_lib nlohmann_json::nlohmann_json)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  gladius_warnings(${name})
endfunction()

gladius_fuzzer(fuzz_minari_reader)
gladius_fuzzer(fuzz_checkpoint)
gladius_fuzzer(fuzz_config)
# The CSV reader belongs to the driver, not the library.
gladius_fuzzer(fuzz_csv ${PROJECT_SOURCE_DIR}/host/cli/csv_matrix.cpp)

# An ordinary program: writes the generated checkpoint seeds.
add_executable(gladius_fuzz_seeds make_fuzz_seeds.cpp)
target_include_directories(gladius_fuzz_seeds PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(gladius_fuzz_seeds PRIVATE gladius_lib)
gladius_warnings(gladius_fuzz_seeds)
