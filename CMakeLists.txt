cmake_minimum_required(VERSION 3.25)
project(gladius VERSION 0.1.0 DESCRIPTION "Off-GLADIUS offline RL on GPU and CPU" LANGUAGES C CXX)

include(CheckLanguage)
check_language(CUDA)
if(CMAKE_CUDA_COMPILER)
  set(gladius_cuda_default ON)
else()
  set(gladius_cuda_default OFF)
endif()

option(GLADIUS_CUDA "Build the CUDA backend (kernels/ for CUDA arch 90)" ${gladius_cuda_default})
option(GLADIUS_TESTS "Build the GoogleTest suite" ON)
option(GLADIUS_BENCH "Build the Google Benchmark microbenchmarks" ON)
option(GLADIUS_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(BUILD_SHARED_LIBS "Build libgladius as a shared library" ON)
option(GLADIUS_FUZZ "Build the libFuzzer targets in fuzz/ (clang; instruments every target)" OFF)
option(GLADIUS_PYTHON "Build the Python package gladius (python/; needs Python and nanobind)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GladiusWarnings)

if(GLADIUS_FUZZ)
  # Everything, libgladius included, carries libFuzzer's coverage and ASan + UBSan, so a defect
  # anywhere under a reader stops the fuzzer at its first bad access.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(GLADIUS_CUDA)
  if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
    set(CMAKE_CUDA_ARCHITECTURES 90)
  endif()
  enable_language(CUDA)
  if(CMAKE_VERSION VERSION_LESS 3.26)
    # CMake < 3.26 knows no CUDA20 dialect for nvcc (and derives one from CXX_STANDARD): ask
    # nvcc for C++20 directly and tell CMake not to insist on a dialect flag of its own.
    string(APPEND CMAKE_CUDA_FLAGS " -std=c++20")
    set(CMAKE_CUDA_STANDARD_REQUIRED OFF)
  else()
    set(CMAKE_CUDA_STANDARD 20)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
  endif()
  find_package(CUDAToolkit REQUIRED)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(cpptoml REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# MPI runs `gladius sweep --mpi` under mpirun (one rank per GPU); optional.
find_package(MPI QUIET COMPONENTS CXX)
option(GLADIUS_MPI "Build the MPI path of gladius sweep" ${MPI_CXX_FOUND})
if(GLADIUS_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
endif()

configure_file(cmake/version.hpp.in "${CMAKE_CURRENT_BINARY_DIR}/include/gladius/version.hpp" @ONLY)

if(GLADIUS_CUDA)
  add_subdirectory(kernels)
endif()
add_subdirectory(host)
if(GLADIUS_PYTHON)
  add_subdirectory(python)
endif()
if(GLADIUS_FUZZ)
  add_subdirectory(fuzz)
endif()

if(GLADIUS_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(GLADIUS_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# A wheel (pip install ., scikit-build-core) installs only the Python package (python/); the
# C++ package's install rules and export set are for cmake --install.
if(NOT SKBUILD)
  include(GladiusPackage)
endif()
