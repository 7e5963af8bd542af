// Launchers of the CUDA backend's kernels. Plain C++ declarations (no CUDA syntax), so that
// host/cuda compiles with the host compiler. Every launcher enqueues on `stream`, never
// synchronises, and throws std::runtime_error (with file:line) on a launch error. Shapes are
// validated by the caller (host/cuda/cuda_backend.cpp).
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <cstdint>

#include "gladius/adam.hpp"
#include "gladius/behavior_cloning.hpp"
#include "gladius/cql.hpp"
#include "gladius/optidice.hpp"
#include "gladius/sample_layout.hpp"
#include "gladius/soft_bellman.hpp"
#include "kernels/mlp_shape.hpp"

namespace gladius::kernels {

// One-time per-device setup, outside any graph capture: raises the dynamic shared-memory
// limit of the fused MLP kernels to what kMaxFusedWidth needs.
void configure_mlp_forward();
void configure_mlp_backward();
void configure_ascent_gradient();

// Streaming multiprocessors of the current device (queried once per device).
int multiprocessor_count();

// Batch rows per block of the fused MLP kernels (8, 16 or 32): 32 when that gives the card's
// multiprocessors two blocks each, else 16 when that gives them one each, else 8. Never changes
// a result bit.
int mlp_tile_rows(int replicas, int rows);

// Dynamic shared memory the fused MLP kernels need for a shape and tile height (bytes).
std::size_t mlp_shared_bytes(const MlpShape& shape, int tile_rows);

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

// The weight and bias gradients of mlp_backward alone (its second and third launches), from the
// per-layer output gradients `delta` (hidden-cache layout) and grad_output; `partial` is the
// slice scratch of mlp_backward's workspace (after the delta part).
void mlp_weight_gradients(const MlpShape& shape, int replicas, int rows, const float* input,
                          std::size_t input_replica_stride, const float* hidden, const float* delta,
                          const float* grad_output, float* grad_params, float* partial,
                          cudaStream_t stream);

// Floats of scratch ascent_gradient needs.
std::size_t ascent_gradient_workspace_floats(const MlpShape& shape, int replicas, int rows);

// mlp_forward (output xi_out, which must be loss.xi) + soft_bellman_ascent(loss) + mlp_backward
// (grad_input none) of one xi step, in three kernels (kernels/ascent_gradient.cu). `tickets`
// holds loss.replicas device unsigneds, zero between launches (the kernel leaves them zero);
// launches that share them must not overlap.
void ascent_gradient(const MlpShape& shape, const AscentArgs& loss, const float* params,
                     const float* input, std::size_t input_replica_stride, float* hidden,
                     float* xi_out, float* grad_params, float* workspace, unsigned* tickets,
                     cudaStream_t stream);

void soft_bellman_descent(const DescentArgs& args, cudaStream_t stream);
void soft_bellman_ascent(const AscentArgs& args, cudaStream_t stream);
void cql_loss(const CqlArgs& args, cudaStream_t stream);
void behavior_cloning_loss(const BehaviorCloningArgs& args, cudaStream_t stream);
void optidice_loss(const OptiDiceArgs& args, cudaStream_t stream);
// dst[i] += src[i]; count > 0.
void add_to(float* dst, const float* src, std::size_t count, cudaStream_t stream);
// The Adam pass, which also advances *args.step. `ticket` is one device unsigned, zero
// between launches (the kernel leaves it zero); launches that share it must not overlap.
void adam_step(const AdamArgs& args, unsigned* ticket, cudaStream_t stream);
void sample_transitions(const DatasetView& data, const SampleArgs& args, cudaStream_t stream);
void increment_counter(std::int64_t* counter, cudaStream_t stream);

}  // namespace gladius::kernels
