// The Backend: coarse, stream-ordered operations on device-resident arrays (docs/DESIGN.md §2).
// The memory types are in gladius/device_memory.hpp; each operation's argument struct sits beside
// the row math it runs (soft_bellman.hpp, cql.hpp, behavior_cloning.hpp, optidice.hpp, adam.hpp,
// sample_layout.hpp), with a validate() that both backends call before they run it.
//
// Every array an operation touches lives in memory the backend allocated (host memory for the
// CPU backend, device memory for CUDA). Operations carry a leading replica dimension R: array
// arguments are replica-major, replica r's slice starting at r * (per-replica size). Operations
// are asynchronous on CUDA; only copy_to_host() and synchronize() wait.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "gladius/adam.hpp"
#include "gladius/behavior_cloning.hpp"
#include "gladius/cql.hpp"
#include "gladius/device_memory.hpp"
#include "gladius/loss_metrics.hpp"
#include "gladius/mlp.hpp"
#include "gladius/optidice.hpp"
#include "gladius/sample_layout.hpp"
#include "gladius/soft_bellman.hpp"

namespace gladius {

enum class BackendKind { kCpu, kCuda };

class Backend {
 public:
  virtual ~Backend() = default;

  virtual BackendKind kind() const = 0;
  virtual std::string name() const = 0;

  virtual DeviceBuffer allocate(std::size_t bytes) = 0;
  virtual void copy_to_device(void* dst, const void* src, std::size_t bytes) = 0;
  virtual void copy_to_host(void* dst, const void* src, std::size_t bytes) = 0;
  virtual void fill_zero(void* dst, std::size_t bytes) = 0;
  // dst = src, both backend memory; stream-ordered and capturable (e.g. a target-network
  // update). The ranges must not overlap.
  virtual void copy_device(void* dst, const void* src, std::size_t bytes) = 0;
  // dst[i] += src[i] for i < count, stream-ordered (e.g. summing two backward passes).
  virtual void add_to(float* dst, const float* src, std::size_t count) = 0;
  virtual void synchronize() = 0;

  // output = MLP(input) for each replica; hidden receives the post-ReLU activations
  // (R x rows x hidden_total, layer l at rows * hidden_offset(l)) for a later backward.
  // Input row-block of replica r starts at input + r * input_replica_stride.
  virtual void mlp_forward(const MlpLayout& layout, int replicas, int rows, const float* params,
                           const float* input, std::size_t input_replica_stride, float* hidden,
                           float* output) = 0;

  // grad_params (R x stride, overwritten) = sum over rows of d(output . grad_output)/d params;
  // grad_input (R x rows x input_dim, may be null) likewise w.r.t. the input. The reduction
  // over rows is deterministic.
  virtual void mlp_backward(const MlpLayout& layout, int replicas, int rows, const float* params,
                            const float* input, std::size_t input_replica_stride,
                            const float* hidden, const float* grad_output, float* grad_params,
                            float* grad_input) = 0;

  virtual void soft_bellman_descent(const DescentArgs& args) = 0;
  virtual void soft_bellman_ascent(const AscentArgs& args) = 0;

  // One xi step's gradient: mlp_forward of the xi network on loss.batch rows into `output`
  // (which must be loss.xi), soft_bellman_ascent(loss), then mlp_backward from loss.grad_xi into
  // grad_params (no input gradient); loss.replicas replicas. The default runs those three; a
  // backend may fuse them, computing the same numbers.
  virtual void ascent_gradient(const MlpLayout& layout, const float* params, const float* input,
                               std::size_t input_replica_stride, float* hidden, float* output,
                               const AscentArgs& loss, float* grad_params);
  virtual void cql_loss(const CqlArgs& args) = 0;
  virtual void behavior_cloning_loss(const BehaviorCloningArgs& args) = 0;
  virtual void optidice_loss(const OptiDiceArgs& args) = 0;
  virtual void adam_step(const AdamArgs& args) = 0;
  virtual void sample_transitions(const DatasetView& data, const SampleArgs& args) = 0;
  // *counter += 1, stream-ordered.
  virtual void increment(std::int64_t* counter) = 0;

  // Runs `body` (a sequence of the operations above, no host reads) `times` times. The CUDA
  // backend captures it once per key into a CUDA graph and replays it; the CPU calls it.
  virtual void repeat(std::string_view key, const std::function<void()>& body,
                      std::int64_t times) = 0;

  template <class T>
  DeviceArray<T> allocate_array(std::size_t count) {
    DeviceArray<T> array(allocate(count * sizeof(T)), count);
    fill_zero(array.data(), count * sizeof(T));
    return array;
  }

 protected:
  // What ascent_gradient needs of its arguments beyond what its three operations check: output
  // is loss.xi, and the layout's outputs are the loss's actions. Throws std::invalid_argument.
  static void require_ascent_gradient_buffers(const MlpLayout& layout, const float* output,
                                              const AscentArgs& loss);

 private:
  friend class DeviceBuffer;
  virtual void release(void* data) noexcept = 0;
};

// The CPU backend: its own AVX2 + FMA kernels (portable ones elsewhere) on one thread pool
// (docs/DESIGN.md section 4). `threads` = 0 takes OpenMP's count: the cores this process may
// run on, or OMP_NUM_THREADS.
std::unique_ptr<Backend> make_cpu_backend(int threads = 0);
// The CUDA backend on `device`; throws std::runtime_error when gladius was built without CUDA
// or no usable GPU is present (the message says which).
std::unique_ptr<Backend> make_cuda_backend(int device = 0);
// "cpu" or "cuda"; throws std::invalid_argument for anything else.
std::unique_ptr<Backend> make_backend(std::string_view name);
// True when a CUDA device is usable by this build.
bool cuda_available();

}  // namespace gladius
