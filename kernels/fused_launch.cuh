// How the fused MLP kernels (kernels/mlp_forward.cu, mlp_backward.cu's data chain and
// ascent_gradient.cu) are set up and launched: one kernel instance per tile height
// (TileRows<8>, <16> and <32>), a grid of (row tiles, replicas) blocks of kTileThreads threads,
// and the dynamic shared memory of mlp_shared_bytes.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>

#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"
#include "kernels/mlp_shape.hpp"
#include "kernels/tile_matmul.cuh"

namespace gladius::kernels {

// kernel_of(TileRows<k>{}) is the kernel instance for tile height k. Raises the dynamic
// shared-memory limit of every instance to what the widest shape needs (once per device,
// outside any graph capture).
template <class KernelOf>
void allow_fused_shared_memory(KernelOf kernel_of) {
  MlpShape widest;
  widest.max_width = kMaxFusedWidth;
  for_each_tile_rows([&](auto tile) {
    GLADIUS_CUDA_CHECK(cudaFuncSetAttribute(kernel_of(tile),
                                            cudaFuncAttributeMaxDynamicSharedMemorySize,
                                            int(mlp_shared_bytes(widest, decltype(tile)::value))));
  });
}

// launch(tile, grid, block, shared_bytes) with the tile height mlp_tile_rows picks for
// R x rows, then the launch check.
template <class Launch>
void launch_fused_tiles(const MlpShape& shape, int replicas, int rows, Launch&& launch) {
  const int tile_rows = mlp_tile_rows(replicas, rows);
  const dim3 grid((rows + tile_rows - 1) / tile_rows, replicas);
  const dim3 block(kThreadsX, kThreadsY);
  const std::size_t bytes = mlp_shared_bytes(shape, tile_rows);
  with_tile_rows(tile_rows, [&](auto tile) { launch(tile, grid, block, bytes); });
  GLADIUS_CUDA_CHECK_LAUNCH();
}

}  // namespace gladius::kernels
