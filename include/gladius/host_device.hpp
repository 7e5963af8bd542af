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

// a * b and a + b (T float or double), each rounded once and never fused into an FMA. nvcc
// contracts a * b + c into one FMA wherever it sees fit; the host build (x86-64 without FMA
// instructions) never does. A shared formula written with these (gladius::adam_update) rounds
// the same on the device as on the host.
template <class T>
GLADIUS_HOST_DEVICE T mul_rn(T a, T b) {
#if defined(__CUDA_ARCH__)
  if constexpr (sizeof(T) == sizeof(float)) {
    return __fmul_rn(a, b);
  } else {
    return __dmul_rn(a, b);
  }
#else
  return a * b;
#endif
}
template <class T>
GLADIUS_HOST_DEVICE T add_rn(T a, T b) {
#if defined(__CUDA_ARCH__)
  if constexpr (sizeof(T) == sizeof(float)) {
    return __fadd_rn(a, b);
  } else {
    return __dadd_rn(a, b);
  }
#else
  return a + b;
#endif
}

}  // namespace gladius
