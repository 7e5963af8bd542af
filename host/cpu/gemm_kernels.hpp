// The CPU backend's matrix product (docs/DESIGN.md §4.3): C = epilogue(A B) for one block of
// rows of an MLP layer, single-threaded. B comes packed into column panels of kPanelWidth floats
// (zero-padded), so the inner loop reads it contiguously; A is read through two strides, so the
// same kernel serves X W^T (forward), G W (input gradient) and G^T X (weight gradient) without
// transposing A.
//
// Every element of C is one fused multiply-add chain over k = 0 .. K-1 in that order, whatever
// the block sizes or the thread that runs it, so a row's result does not depend on how the rows
// were split into chunks (the CPU backend's results do not depend on its thread count).
#pragma once

#include <cstddef>

namespace gladius::cpu {

constexpr int kPanelWidth = 8;

// Floats of the packed form of a K x N matrix B: ceil(N / 8) panels of K x 8.
std::size_t packed_panel_floats(int k, int n);

// Packs B (b(k, n) = transposed ? b[n * ldb + k] : b[k * ldb + n]) into `packed`
// (packed_panel_floats(k, n) floats): panel p holds columns 8p .. 8p + 7, row k at 8k, and the
// columns past N are zero.
void pack_panels(const float* b, std::ptrdiff_t ldb, bool transposed, int k, int n, float* packed);

enum class Epilogue {
  kStore,     // C = A B
  kBias,      // C = A B + bias (bias: N floats)
  kBiasRelu,  // C = max(A B + bias, 0)
  kReluMask,  // C = (A B) * [mask > 0] (mask: M x N, row stride ldmask): the ReLU derivative
};

struct GemmArgs {
  int m = 0, n = 0, k = 0;
  const float* a = nullptr;  // a(i, k) = a[i * a_row + k * a_col]
  std::ptrdiff_t a_row = 0, a_col = 0;
  // B in column panels of 8: b(k, n) = packed_b[(n / 8) * b_panel + k * b_k + n % 8]. For
  // pack_panels' form b_k = 8 and b_panel = 8 K (packed_layout()); a row-major B with a multiple
  // of 8 columns can be read in place with b_k = ldb and b_panel = 8 (row_major_layout()).
  const float* packed_b = nullptr;
  std::ptrdiff_t b_k = 0, b_panel = 0;
  float* c = nullptr;  // M x N, row stride ldc
  std::ptrdiff_t ldc = 0;
  Epilogue epilogue = Epilogue::kStore;
  const float* bias = nullptr;
  const float* mask = nullptr;
  std::ptrdiff_t ldmask = 0;

  void packed_layout(const float* packed) {
    packed_b = packed;
    b_k = kPanelWidth;
    b_panel = static_cast<std::ptrdiff_t>(k) * kPanelWidth;
  }
  void row_major_layout(const float* b, std::ptrdiff_t ldb) {
    packed_b = b;
    b_k = ldb;
    b_panel = kPanelWidth;
  }
};

using GemmFunction = void (*)(const GemmArgs&);

// Plain C++ (vectorised by the compiler for the baseline instruction set); a * b + c rounded
// twice.
void gemm_portable(const GemmArgs& args);
// AVX2 + FMA; only callable where the CPU has both (cpu_has_avx2_fma).
void gemm_avx2(const GemmArgs& args);

bool cpu_has_avx2_fma();
// gemm_avx2 where the CPU supports it, else gemm_portable.
GemmFunction best_gemm();

}  // namespace gladius::cpu
