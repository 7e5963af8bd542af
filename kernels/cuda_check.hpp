// CUDA error checks that throw std::runtime_error with the call site and the CUDA error string.
// Usable from host C++ and from .cu launchers.
#pragma once

#include <cuda_runtime_api.h>

#include <stdexcept>
#include <string>

namespace gladius::kernels {

[[noreturn]] inline void throw_cuda_error(cudaError_t error, const char* what, const char* file,
                                          int line) {
  throw std::runtime_error(std::string(file) + ":" + std::to_string(line) + ": " + what +
                           " failed: " + cudaGetErrorName(error) + ": " +
                           cudaGetErrorString(error));
}

}  // namespace gladius::kernels

// Evaluates a cudaError_t expression; throws on anything but cudaSuccess.
#define GLADIUS_CUDA_CHECK(expr)                                                             \
  do {                                                                                       \
    const cudaError_t gladius_cuda_status_ = (expr);                                         \
    if (gladius_cuda_status_ != cudaSuccess)                                                 \
      ::gladius::kernels::throw_cuda_error(gladius_cuda_status_, #expr, __FILE__, __LINE__); \
  } while (0)

// After a kernel launch: reports a bad launch configuration (or an earlier asynchronous
// error) at the launch site.
#define GLADIUS_CUDA_CHECK_LAUNCH() GLADIUS_CUDA_CHECK(cudaGetLastError())
