// adam_kernels.hpp's AVX2 version: gladius::adam_update on 8 floats at a time, operation for
// operation (compiled with -mavx2 -mfma, host/cpu/sources.cmake; no FMA is used, so every product
// and sum is rounded on its own as in the scalar code). It includes no header with inline code
// (gladius/adam.hpp among them), so no AVX2 copy of a shared inline function can reach the rest
// of the library; the tail past the last multiple of 8 is the caller's (adam_portable.cpp).
#include "host/cpu/adam_kernels.hpp"

#if defined(__AVX2__)

#include <immintrin.h>

namespace gladius::cpu {

std::size_t adam_range_avx2(const AdamRange& r) {
  const __m256 beta1 = _mm256_set1_ps(r.beta1), beta2 = _mm256_set1_ps(r.beta2);
  const __m256 one_minus_beta1 = _mm256_set1_ps(1.0f - r.beta1);
  const __m256 one_minus_beta2 = _mm256_set1_ps(1.0f - r.beta2);
  const __m256 bias1 = _mm256_set1_ps(r.bias1), bias2 = _mm256_set1_ps(r.bias2);
  const __m256 lr = _mm256_set1_ps(r.lr), eps = _mm256_set1_ps(r.eps);
  const __m256 clip = _mm256_set1_ps(r.grad_clip), neg_clip = _mm256_set1_ps(-r.grad_clip);
  const __m256 decay = _mm256_set1_ps(1.0f - r.lr * r.weight_decay);
  const bool clipping = r.grad_clip > 0.0f, decaying = r.weight_decay > 0.0f;
  std::size_t i = 0;
  for (; i + 8 <= r.count; i += 8) {
    __m256 g = _mm256_loadu_ps(r.grads + i);
    __m256 p = _mm256_loadu_ps(r.params + i);
    __m256 m = _mm256_loadu_ps(r.m + i);
    __m256 v = _mm256_loadu_ps(r.v + i);
    if (clipping) {
      // g > c ? c : (g < -c ? -c : g); a NaN passes through, as in the scalar code.
      const __m256 below = _mm256_cmp_ps(g, neg_clip, _CMP_LT_OQ);
      const __m256 above = _mm256_cmp_ps(g, clip, _CMP_GT_OQ);
      g = _mm256_blendv_ps(_mm256_blendv_ps(g, neg_clip, below), clip, above);
    }
    if (decaying) p = _mm256_mul_ps(p, decay);
    m = _mm256_add_ps(_mm256_mul_ps(beta1, m), _mm256_mul_ps(one_minus_beta1, g));
    v = _mm256_add_ps(_mm256_mul_ps(beta2, v), _mm256_mul_ps(_mm256_mul_ps(one_minus_beta2, g), g));
    const __m256 m_hat = _mm256_div_ps(m, bias1);
    const __m256 v_hat = _mm256_div_ps(v, bias2);
    const __m256 step =
        _mm256_div_ps(_mm256_mul_ps(lr, m_hat), _mm256_add_ps(_mm256_sqrt_ps(v_hat), eps));
    p = _mm256_sub_ps(p, step);
    _mm256_storeu_ps(r.params + i, p);
    _mm256_storeu_ps(r.m + i, m);
    _mm256_storeu_ps(r.v + i, v);
  }
  return i;
}

}  // namespace gladius::cpu

#else

#include <stdexcept>

namespace gladius::cpu {

std::size_t adam_range_avx2(const AdamRange& /*range*/) {
  throw std::logic_error("adam_range_avx2: this build has no AVX2 kernel (not an x86-64 target)");
}

}  // namespace gladius::cpu

#endif
