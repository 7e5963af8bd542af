// The CUDA backend (docs/DESIGN.md section 2): the Backend operations as fused kernels on one CUDA
// stream, repeat() as cached CUDA graphs. Internal header: the public entry point is
// gladius::make_cuda_backend(); benchmarks include this to time on the backend's stream.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "gladius/backend.hpp"

namespace gladius {

class CudaBackend final : public Backend {
 public:
  explicit CudaBackend(int device);
  ~CudaBackend() override;
  CudaBackend(const CudaBackend&) = delete;
  CudaBackend& operator=(const CudaBackend&) = delete;

  BackendKind kind() const override { return BackendKind::kCuda; }
  std::string name() const override { return name_; }

  DeviceBuffer allocate(std::size_t bytes) override;
  void copy_to_device(void* dst, const void* src, std::size_t bytes) override;
  void copy_to_host(void* dst, const void* src, std::size_t bytes) override;
  void fill_zero(void* dst, std::size_t bytes) override;
  void copy_device(void* dst, const void* src, std::size_t bytes) override;
  void add_to(float* dst, const float* src, std::size_t count) override;
  void synchronize() override;

  void mlp_forward(const MlpLayout& layout, int replicas, int rows, const float* params,
                   const float* input, std::size_t input_replica_stride, float* hidden,
                   float* output) override;
  void mlp_backward(const MlpLayout& layout, int replicas, int rows, const float* params,
                    const float* input, std::size_t input_replica_stride, const float* hidden,
                    const float* grad_output, float* grad_params, float* grad_input) override;
  void soft_bellman_descent(const DescentArgs& args) override;
  void soft_bellman_ascent(const AscentArgs& args) override;
  void ascent_gradient(const MlpLayout& layout, const float* params, const float* input,
                       std::size_t input_replica_stride, float* hidden, float* output,
                       const AscentArgs& loss, float* grad_params) override;
  void cql_loss(const CqlArgs& args) override;
  void behavior_cloning_loss(const BehaviorCloningArgs& args) override;
  void optidice_loss(const OptiDiceArgs& args) override;
  void adam_step(const AdamArgs& args) override;
  void sample_transitions(const DatasetView& data, const SampleArgs& args) override;
  void increment(std::int64_t* counter) override;
  void repeat(std::string_view key, const std::function<void()>& body, std::int64_t times) override;

  // The stream every operation is enqueued on (for event timing in benchmarks).
  cudaStream_t stream() const { return stream_; }
  int device() const { return device_; }
  // Number of graphs repeat() has captured and cached.
  std::size_t cached_graphs() const { return graphs_.size(); }

 private:
  void release(void* data) noexcept override;
  // Scratch of at least `floats` floats, grown only outside graph capture. Outgrown buffers
  // stay alive until the backend dies: cached graphs may still point into them.
  float* workspace(std::size_t floats);
  // At least `count` device unsigneds, zero, for the kernels' block tickets (Adam's one, the
  // ascent gradient's one per replica). Every such kernel leaves them zero and the stream orders
  // the launches, so they share one buffer; grown only outside graph capture, like the
  // workspace.
  unsigned* block_tickets(int count);
  void require_not_capturing(const char* operation) const;

  int device_ = 0;
  std::string name_;
  cudaStream_t stream_ = nullptr;
  bool capturing_ = false;
  void* workspace_ = nullptr;
  std::size_t workspace_floats_ = 0;
  std::vector<void*> retired_workspaces_;
  unsigned* block_tickets_ = nullptr;
  int block_ticket_count_ = 0;
  std::map<std::string, cudaGraphExec_t, std::less<>> graphs_;
};

}  // namespace gladius
