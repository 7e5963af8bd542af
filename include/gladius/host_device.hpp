// Qualifiers and math overloads for code compiled both by the host compiler and by nvcc.
#pragma once

#include <cmath>

#if defined(__CUDACC__)
#define GLADIUS_HOST_DEVICE __host__ __device__ __forceinline__
#else
#define GLADIUS_HOST_DEVICE inline
#endif

namespace gladius {

GLADIUS_HOST_DEVICE float math_exp(float x) {
  return expf(x);
}
GLADIUS_HOST_DEVICE double math_exp(double x) {
  return exp(x);
}
GLADIUS_HOST_DEVICE float math_log(float x) {
  return logf(x);
}
GLADIUS_HOST_DEVICE double math_log(double x) {
  return log(x);
}
GLADIUS_HOST_DEVICE float math_sqrt(float x) {
  return sqrtf(x);
}
GLADIUS_HOST_DEVICE double math_sqrt(double x) {
  return sqrt(x);
}

}  // namespace gladius
