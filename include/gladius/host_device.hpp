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

// a * b and a + b (T float or double) rounded once each and never fused into one FMA. nvcc
// contracts a * b + c into an FMA where it sees fit, and its choice can differ between two kernels
// that inline the same expression; these keep a shared formula (gladius::adam_update) the same bits
// wherever it is compiled. The host compiler does not contract (no -ffp-contract=fast).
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
