// The register-blocked product behind gemm_kernels.hpp, written once over an instruction-set
// traits type `Isa` (8-float vectors: load, broadcast, multiply-add, ...). Each translation unit
// that includes this header compiles it for its own instruction set with its own `Isa` in an
// unnamed namespace; the templates are static, so instantiations for different instruction sets
// never meet at link time.
//
// Blocking: an MR x (8 NV) block of C lives in registers (6 x 2 panels or 12 x 1 panel: 12
// accumulators, the panel loads and 1 broadcast in AVX2's 16 registers) while k runs over all
// of K; column panels are the outer loop, so one or two panels of B (K x 16 floats) stay in L1
// while the row blocks of A stream past.
#pragma once

#include <cstddef>

#include "host/cpu/gemm_kernels.hpp"

template <class Isa, int MR, int NV>
static void gemm_block(const gladius::cpu::GemmArgs& g, int row0, int panel0, int columns) {
  using V = typename Isa::V;
  constexpr int W = gladius::cpu::kPanelWidth;
  V acc[MR][NV];
#pragma GCC unroll 12
  for (int i = 0; i < MR; ++i) {
#pragma GCC unroll 2
    for (int j = 0; j < NV; ++j) acc[i][j] = Isa::zero();
  }
  const float* b = g.packed_b + panel0 * g.b_panel;
  const float* a = g.a + row0 * g.a_row;
  for (int k = 0; k < g.k; ++k) {
    V bv[NV];
#pragma GCC unroll 2
    for (int j = 0; j < NV; ++j) bv[j] = Isa::load(b + j * g.b_panel + k * g.b_k);
    const float* ak = a + k * g.a_col;
#pragma GCC unroll 12
    for (int i = 0; i < MR; ++i) {
      const V ai = Isa::broadcast(ak + i * g.a_row);
#pragma GCC unroll 2
      for (int j = 0; j < NV; ++j) acc[i][j] = Isa::fmadd(ai, bv[j], acc[i][j]);
    }
  }
  const int col0 = panel0 * W;
#pragma GCC unroll 12
  for (int i = 0; i < MR; ++i) {
    float* c = g.c + (row0 + i) * g.ldc + col0;
#pragma GCC unroll 2
    for (int j = 0; j < NV; ++j) {
      const int count = columns - j * W < W ? columns - j * W : W;
      V v = acc[i][j];
      switch (g.epilogue) {
        case gladius::cpu::Epilogue::kStore:
          break;
        case gladius::cpu::Epilogue::kBias:
          v = Isa::add(v, Isa::load_partial(g.bias + col0 + j * W, count));
          break;
        case gladius::cpu::Epilogue::kBiasRelu:
          v = Isa::relu(Isa::add(v, Isa::load_partial(g.bias + col0 + j * W, count)));
          break;
        case gladius::cpu::Epilogue::kReluMask:
          v = Isa::mask_positive(
              v, Isa::load_partial(g.mask + (row0 + i) * g.ldmask + col0 + j * W, count));
          break;
      }
      Isa::store_partial(c + j * W, v, count);
    }
  }
}

template <class Isa, int NV>
static void gemm_rows(const gladius::cpu::GemmArgs& g, int panel0, int columns) {
  int row = 0;
  if constexpr (NV == 1) {
    // One panel: 12 rows keep 12 accumulators in flight, enough to hide the FMA latency.
    for (; row + 12 <= g.m; row += 12) gemm_block<Isa, 12, 1>(g, row, panel0, columns);
  }
  for (; row + 6 <= g.m; row += 6) gemm_block<Isa, 6, NV>(g, row, panel0, columns);
  switch (g.m - row) {
    case 5:
      gemm_block<Isa, 5, NV>(g, row, panel0, columns);
      break;
    case 4:
      gemm_block<Isa, 4, NV>(g, row, panel0, columns);
      break;
    case 3:
      gemm_block<Isa, 3, NV>(g, row, panel0, columns);
      break;
    case 2:
      gemm_block<Isa, 2, NV>(g, row, panel0, columns);
      break;
    case 1:
      gemm_block<Isa, 1, NV>(g, row, panel0, columns);
      break;
    default:
      break;
  }
}

template <class Isa>
static void gemm_all(const gladius::cpu::GemmArgs& g) {
  constexpr int W = gladius::cpu::kPanelWidth;
  const int panels = (g.n + W - 1) / W;
  int panel = 0;
  for (; panel + 2 <= panels; panel += 2) {
    const int columns = g.n - panel * W < 2 * W ? g.n - panel * W : 2 * W;
    gemm_rows<Isa, 2>(g, panel, columns);
  }
  if (panel < panels) gemm_rows<Isa, 1>(g, panel, g.n - panel * W);
}
