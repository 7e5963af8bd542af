// gemm_kernels.hpp's product for CPUs with AVX2 and FMA: this file alone is compiled with
// -mavx2 -mfma (host/cpu/sources.cmake), and gemm_avx2 runs only where cpu_has_avx2_fma() says
// the CPU has both (docs/DESIGN.md §4).
#include "host/cpu/gemm_kernels.hpp"

#if defined(__AVX2__) && defined(__FMA__)

#include <immintrin.h>

#include "host/cpu/gemm_microkernel.hpp"

namespace gladius::cpu {
namespace {

struct Avx2Isa {
  using V = __m256;
  static V zero() { return _mm256_setzero_ps(); }
  static V load(const float* p) { return _mm256_loadu_ps(p); }
  static V broadcast(const float* p) { return _mm256_broadcast_ss(p); }
  static V fmadd(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  static V add(V a, V b) { return _mm256_add_ps(a, b); }
  // max(0, v) with v second, so a NaN stays NaN (maxps returns its second operand on NaN).
  static V relu(V v) { return _mm256_max_ps(_mm256_setzero_ps(), v); }
  // g * [x > 0] as a product (not a select), as the reference computes it.
  static V mask_positive(V g, V x) {
    const V positive = _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_GT_OQ);
    return _mm256_mul_ps(g, _mm256_and_ps(positive, _mm256_set1_ps(1.0f)));
  }
  static __m256i lanes_below(int count) {
    return _mm256_cmpgt_epi32(_mm256_set1_epi32(count), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  }
  // Lanes at or past `count` are neither read nor written (masked, so they cannot fault).
  static V load_partial(const float* p, int count) {
    return count >= kPanelWidth ? _mm256_loadu_ps(p) : _mm256_maskload_ps(p, lanes_below(count));
  }
  static void store_partial(float* p, V v, int count) {
    if (count >= kPanelWidth) {
      _mm256_storeu_ps(p, v);
    } else {
      _mm256_maskstore_ps(p, lanes_below(count), v);
    }
  }
};

}  // namespace

void gemm_avx2(const GemmArgs& args) {
  gemm_all<Avx2Isa>(args);
}

}  // namespace gladius::cpu

#else

#include <stdexcept>

namespace gladius::cpu {

void gemm_avx2(const GemmArgs& /*args*/) {
  throw std::logic_error("gemm_avx2: this build has no AVX2 kernel (not an x86-64 target)");
}

}  // namespace gladius::cpu

#endif
