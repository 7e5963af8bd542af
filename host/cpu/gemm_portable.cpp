// gemm_kernels.hpp's product in plain C++, for CPUs without AVX2 + FMA, and the packing and
// instruction-set dispatch that both versions share (docs/DESIGN.md §4).
#include <algorithm>
#include <cstddef>

#include "host/cpu/gemm_kernels.hpp"
#include "host/cpu/gemm_microkernel.hpp"

namespace gladius::cpu {
namespace {

struct PortableIsa {
  struct V {
    float v[kPanelWidth];
  };
  static V zero() { return V{}; }
  static V load(const float* p) {
    V r;
    for (int i = 0; i < kPanelWidth; ++i) r.v[i] = p[i];
    return r;
  }
  static V broadcast(const float* p) {
    V r;
    for (int i = 0; i < kPanelWidth; ++i) r.v[i] = *p;
    return r;
  }
  static V fmadd(V a, V b, V c) {
    for (int i = 0; i < kPanelWidth; ++i) c.v[i] = a.v[i] * b.v[i] + c.v[i];
    return c;
  }
  static V add(V a, V b) {
    for (int i = 0; i < kPanelWidth; ++i) a.v[i] += b.v[i];
    return a;
  }
  static V relu(V a) {
    for (int i = 0; i < kPanelWidth; ++i) a.v[i] = a.v[i] < 0.0f ? 0.0f : a.v[i];
    return a;
  }
  static V mask_positive(V g, V x) {
    for (int i = 0; i < kPanelWidth; ++i) g.v[i] *= x.v[i] > 0.0f ? 1.0f : 0.0f;
    return g;
  }
  static V load_partial(const float* p, int count) {
    V r{};
    for (int i = 0; i < count && i < kPanelWidth; ++i) r.v[i] = p[i];
    return r;
  }
  static void store_partial(float* p, V v, int count) {
    for (int i = 0; i < count && i < kPanelWidth; ++i) p[i] = v.v[i];
  }
};

}  // namespace

std::size_t packed_panel_floats(int k, int n) {
  const std::size_t panels = (static_cast<std::size_t>(n) + kPanelWidth - 1) / kPanelWidth;
  return panels * static_cast<std::size_t>(k) * kPanelWidth;
}

void pack_panels(const float* b, std::ptrdiff_t ldb, bool transposed, int k, int n, float* packed) {
  const int panels = (n + kPanelWidth - 1) / kPanelWidth;
  for (int p = 0; p < panels; ++p) {
    const int col0 = p * kPanelWidth;
    const int columns = std::min(kPanelWidth, n - col0);
    float* dst = packed + static_cast<std::ptrdiff_t>(p) * k * kPanelWidth;
    for (int kk = 0; kk < k; ++kk) {
      float* row = dst + static_cast<std::ptrdiff_t>(kk) * kPanelWidth;
      if (transposed) {
        for (int c = 0; c < columns; ++c) row[c] = b[(col0 + c) * ldb + kk];
      } else {
        const float* src = b + kk * ldb + col0;
        for (int c = 0; c < columns; ++c) row[c] = src[c];
      }
      for (int c = columns; c < kPanelWidth; ++c) row[c] = 0.0f;
    }
  }
}

void gemm_portable(const GemmArgs& args) {
  gemm_all<PortableIsa>(args);
}

bool cpu_has_avx2_fma() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

GemmFunction best_gemm() {
  return cpu_has_avx2_fma() ? &gemm_avx2 : &gemm_portable;
}

}  // namespace gladius::cpu
