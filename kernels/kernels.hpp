// Launchers of the CUDA backend's kernels. Plain C++ declarations (no CUDA syntax), so that
// host/cuda compiles with the host compiler. Every launcher enqueues on `stream`, never
// synchronises, and throws std::runtime_error (with file:line) on a launch error. Shapes are
// validated by the caller (host/cuda/cuda_backend.cpp).
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <cstdint>

#include "gladius/backend.hpp"
#include "kernels/mlp_shape.hpp"

namespace gladius::kernels {

// One-time per-device setup, outside any graph capture: raises the dynamic shared-memory
// limit of the fused MLP kernels to what kMaxFusedWidth needs.
void configure_mlp_forward();
void configure_mlp_backward();

// Dynamic shared memory the fused MLP kernels need for a shape (bytes).
std::size_t mlp_shared_bytes(const MlpShape& shape);

void mlp_forward(const MlpShape& shape, int replicas, int rows, const float* params,
                 const float* input, std::size_t input_replica_stride, float* hidden, float* output,
                 cudaStream_t stream);

// Floats of scratch mlp_backward needs: the per-layer output gradients (hidden-cache layout)
// and the per-slice weight-gradient partial sums.
std::size_t mlp_backward_workspace_floats(const MlpShape& shape, int replicas, int rows);

void mlp_backward(const MlpShape& shape, int replicas, int rows, const float* params,
                  const float* input, std::size_t input_replica_stride, const float* hidden,
                  const float* grad_output, float* grad_params, float* grad_input, float* workspace,
                  cudaStream_t stream);

void soft_bellman_descent(const DescentArgs& args, cudaStream_t stream);
void soft_bellman_ascent(const AscentArgs& args, cudaStream_t stream);
void cql_loss(const CqlArgs& args, cudaStream_t stream);
void optidice_loss(const OptiDiceArgs& args, cudaStream_t stream);
// dst[i] += src[i]; count > 0.
void add_to(float* dst, const float* src, std::size_t count, cudaStream_t stream);
// The Adam pass; does not touch *args.step (see increment_counter).
void adam_step(const AdamArgs& args, cudaStream_t stream);
void sample_transitions(const DatasetView& data, const SampleArgs& args, cudaStream_t stream);
void increment_counter(std::int64_t* counter, cudaStream_t stream);

}  // namespace gladius::kernels
