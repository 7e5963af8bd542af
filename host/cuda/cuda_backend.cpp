// CudaBackend: validates shapes, sizes scratch, and enqueues the kernels of kernels/ on one
// stream; repeat() captures its body into a CUDA graph once per key and replays it.
#if defined(GLADIUS_HAVE_CUDA)

#include "host/cuda/cuda_backend.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "gladius/soft_bellman.hpp"
#include "kernels/cuda_check.hpp"
#include "kernels/kernels.hpp"
#include "kernels/mlp_shape.hpp"

namespace gladius {
namespace {

// The largest grid.y / grid.z the replica axis may take.
constexpr int kMaxReplicas = 65535;

[[noreturn]] void bad_argument(const char* operation, const std::string& what) {
  throw std::invalid_argument(std::string("CudaBackend::") + operation + ": " + what);
}

void require_positive(const char* operation, const char* name, long long value) {
  if (value <= 0)
    bad_argument(operation, std::string(name) + " must be > 0 (got " + std::to_string(value) + ")");
}

void require_replicas(const char* operation, int replicas) {
  require_positive(operation, "replicas", replicas);
  if (replicas > kMaxReplicas)
    bad_argument(operation, "replicas must be <= " + std::to_string(kMaxReplicas) + " (got " +
                                std::to_string(replicas) + ")");
}

void require_pointer(const char* operation, const char* name, const void* pointer) {
  if (pointer == nullptr) bad_argument(operation, std::string(name) + " must not be null");
}

void require_fused_width(const char* operation, const char* name, int width) {
  if (width <= 0 || width > kernels::kMaxFusedWidth)
    bad_argument(operation, std::string(name) + " must be in [1, " +
                                std::to_string(kernels::kMaxFusedWidth) +
                                "] for the fused MLP kernels (got " + std::to_string(width) + ")");
}

// The kernels' shape table, refusing what the fused path cannot hold.
kernels::MlpShape fused_shape(const char* operation, const MlpLayout& layout) {
  const MlpSpec& spec = layout.spec();
  if (spec.normalizes())
    bad_argument(operation,
                 "the layout has layer norm, which the CUDA kernels do not run yet; train it "
                 "with --backend cpu, or without --layer-norm");
  require_fused_width(operation, "layout input_dim", spec.input_dim);
  require_fused_width(operation, "layout output_dim", spec.output_dim);
  for (std::size_t l = 0; l < spec.hidden.size(); ++l)
    require_fused_width(operation, ("layout hidden[" + std::to_string(l) + "]").c_str(),
                        spec.hidden[l]);
  if (layout.num_layers() > kernels::kMaxFusedLayers)
    bad_argument(operation, "layout has " + std::to_string(layout.num_layers()) +
                                " layers; the fused MLP kernels take at most " +
                                std::to_string(kernels::kMaxFusedLayers));
  kernels::MlpShape shape;
  shape.num_layers = layout.num_layers();
  shape.stride = static_cast<std::int64_t>(layout.stride());
  shape.hidden_total = static_cast<std::int64_t>(layout.hidden_total());
  shape.max_width = 0;
  for (int l = 0; l < layout.num_layers(); ++l) {
    const LayerSlice& slice = layout.layers()[l];
    shape.in[l] = slice.in;
    shape.out[l] = slice.out;
    shape.weight_offset[l] = static_cast<std::int64_t>(slice.weight_offset);
    shape.bias_offset[l] = static_cast<std::int64_t>(slice.bias_offset);
    shape.max_width = std::max({shape.max_width, slice.in, slice.out});
    if (l + 1 < layout.num_layers())
      shape.hidden_offset[l] = static_cast<std::int64_t>(layout.hidden_offset(l));
  }
  return shape;
}

// The checks every pass of a network over R x rows inputs takes; the kernels' shape table.
kernels::MlpShape mlp_pass_shape(const char* operation, const MlpLayout& layout, int replicas,
                                 int rows, const float* params, const float* input,
                                 const float* hidden) {
  const kernels::MlpShape shape = fused_shape(operation, layout);
  require_replicas(operation, replicas);
  require_positive(operation, "rows", rows);
  require_pointer(operation, "params", params);
  require_pointer(operation, "input", input);
  if (shape.num_layers > 1) require_pointer(operation, "hidden", hidden);
  return shape;
}

}  // namespace

CudaBackend::CudaBackend(int device) : device_(device) {
  int count = 0;
  const cudaError_t status = cudaGetDeviceCount(&count);
  if (status != cudaSuccess || count == 0)
    throw std::runtime_error(std::string("CUDA backend: no usable CUDA device (") +
                             (status != cudaSuccess ? cudaGetErrorString(status) : "0 devices") +
                             ")");
  if (device < 0 || device >= count)
    throw std::invalid_argument("make_cuda_backend: device must be in [0, " +
                                std::to_string(count) + ") (got " + std::to_string(device) + ")");
  GLADIUS_CUDA_CHECK(cudaSetDevice(device));
  cudaDeviceProp prop{};
  GLADIUS_CUDA_CHECK(cudaGetDeviceProperties(&prop, device));
  if (prop.major < 9)
    throw std::runtime_error("CUDA backend: device " + std::to_string(device) + " (" + prop.name +
                             ") has compute capability " + std::to_string(prop.major) + "." +
                             std::to_string(prop.minor) +
                             "; gladius kernels are built for 9.0 (Hopper)");
  name_ = "cuda:" + std::to_string(device) + " (" + prop.name + ")";
  kernels::configure_mlp_forward();
  kernels::configure_mlp_backward();
  kernels::configure_ascent_gradient();
  GLADIUS_CUDA_CHECK(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
  block_tickets(1);  // Adam's, so that even its first launch may be inside a graph capture
}

CudaBackend::~CudaBackend() {
  // Destructors must not throw: errors here are ignored.
  cudaStreamSynchronize(stream_);
  for (auto& [key, exec] : graphs_) cudaGraphExecDestroy(exec);
  cudaFree(workspace_);
  cudaFree(block_tickets_);
  for (void* old : retired_workspaces_) cudaFree(old);
  cudaStreamDestroy(stream_);
}

void CudaBackend::require_not_capturing(const char* operation) const {
  if (capturing_)
    throw std::logic_error(std::string("CudaBackend::") + operation +
                           " inside a repeat() body: the body is captured into a CUDA graph "
                           "and may only enqueue stream-ordered operations");
}

DeviceBuffer CudaBackend::allocate(std::size_t bytes) {
  require_not_capturing("allocate");
  void* data = nullptr;
  if (bytes > 0) GLADIUS_CUDA_CHECK(cudaMalloc(&data, bytes));
  return DeviceBuffer(this, data, bytes);
}

void CudaBackend::release(void* data) noexcept {
  if (data != nullptr) cudaFree(data);
}

void CudaBackend::copy_to_device(void* dst, const void* src, std::size_t bytes) {
  require_not_capturing("copy_to_device");
  if (bytes == 0) return;
  // Synchronous: the caller may reuse or free `src` as soon as this returns.
  GLADIUS_CUDA_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDefault, stream_));
  GLADIUS_CUDA_CHECK(cudaStreamSynchronize(stream_));
}

void CudaBackend::copy_to_host(void* dst, const void* src, std::size_t bytes) {
  require_not_capturing("copy_to_host");
  if (bytes == 0) return;
  GLADIUS_CUDA_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDefault, stream_));
  GLADIUS_CUDA_CHECK(cudaStreamSynchronize(stream_));
}

void CudaBackend::fill_zero(void* dst, std::size_t bytes) {
  if (bytes == 0) return;
  GLADIUS_CUDA_CHECK(cudaMemsetAsync(dst, 0, bytes, stream_));
}

void CudaBackend::copy_device(void* dst, const void* src, std::size_t bytes) {
  if (bytes == 0) return;
  require_pointer("copy_device", "dst", dst);
  require_pointer("copy_device", "src", src);
  // Device to device on the stream: no host wait, so it may be captured into a graph.
  GLADIUS_CUDA_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDeviceToDevice, stream_));
}

void CudaBackend::add_to(float* dst, const float* src, std::size_t count) {
  if (count == 0) return;
  require_pointer("add_to", "dst", dst);
  require_pointer("add_to", "src", src);
  kernels::add_to(dst, src, count, stream_);
}

void CudaBackend::synchronize() {
  require_not_capturing("synchronize");
  GLADIUS_CUDA_CHECK(cudaStreamSynchronize(stream_));
}

float* CudaBackend::workspace(std::size_t floats) {
  if (floats <= workspace_floats_) return static_cast<float*>(workspace_);
  if (capturing_)
    throw std::logic_error(
        "CudaBackend: a repeat() body needs more scratch than its eager first run did (its "
        "shapes changed between runs of the same key)");
  if (workspace_ != nullptr) retired_workspaces_.push_back(workspace_);
  workspace_ = nullptr;
  workspace_floats_ = 0;
  GLADIUS_CUDA_CHECK(cudaMalloc(&workspace_, floats * sizeof(float)));
  workspace_floats_ = floats;
  return static_cast<float*>(workspace_);
}

unsigned* CudaBackend::block_tickets(int count) {
  if (count <= block_ticket_count_) return block_tickets_;
  require_not_capturing("block_tickets (first use of a larger replica count)");
  if (block_tickets_ != nullptr) retired_workspaces_.push_back(block_tickets_);
  block_tickets_ = nullptr;
  block_ticket_count_ = 0;
  GLADIUS_CUDA_CHECK(
      cudaMalloc(reinterpret_cast<void**>(&block_tickets_), std::size_t(count) * sizeof(unsigned)));
  // On the backend's stream: a non-blocking stream does not wait for the legacy default stream,
  // so a plain cudaMemset could land after the first kernel that takes a ticket.
  GLADIUS_CUDA_CHECK(
      cudaMemsetAsync(block_tickets_, 0, std::size_t(count) * sizeof(unsigned), stream_));
  block_ticket_count_ = count;
  return block_tickets_;
}

void CudaBackend::mlp_forward(const MlpLayout& layout, int replicas, int rows, const float* params,
                              const float* input, std::size_t input_replica_stride, float* hidden,
                              float* output) {
  constexpr const char* op = "mlp_forward";
  const kernels::MlpShape shape = mlp_pass_shape(op, layout, replicas, rows, params, input, hidden);
  require_pointer(op, "output", output);
  kernels::mlp_forward(shape, replicas, rows, params, input, input_replica_stride, hidden, output,
                       stream_);
}

void CudaBackend::mlp_backward(const MlpLayout& layout, int replicas, int rows, const float* params,
                               const float* input, std::size_t input_replica_stride,
                               const float* hidden, const float* grad_output, float* grad_params,
                               float* grad_input) {
  constexpr const char* op = "mlp_backward";
  const kernels::MlpShape shape = mlp_pass_shape(op, layout, replicas, rows, params, input, hidden);
  require_pointer(op, "grad_output", grad_output);
  require_pointer(op, "grad_params", grad_params);
  float* scratch = workspace(kernels::mlp_backward_workspace_floats(shape, replicas, rows));
  kernels::mlp_backward(shape, replicas, rows, params, input, input_replica_stride, hidden,
                        grad_output, grad_params, grad_input, scratch, stream_);
}

void CudaBackend::soft_bellman_descent(const DescentArgs& args) {
  args.validate();
  require_replicas("soft_bellman_descent", args.replicas);
  kernels::soft_bellman_descent(args, stream_);
}

void CudaBackend::soft_bellman_ascent(const AscentArgs& args) {
  args.validate();
  require_replicas("soft_bellman_ascent", args.replicas);
  kernels::soft_bellman_ascent(args, stream_);
}

void CudaBackend::ascent_gradient(const MlpLayout& layout, const float* params, const float* input,
                                  std::size_t input_replica_stride, float* hidden, float* output,
                                  const AscentArgs& loss, float* grad_params) {
  constexpr const char* op = "ascent_gradient";
  loss.validate();
  require_replicas(op, loss.replicas);
  const kernels::MlpShape shape =
      mlp_pass_shape(op, layout, loss.replicas, loss.batch, params, input, hidden);
  require_pointer(op, "output", output);
  require_pointer(op, "grad_params", grad_params);
  require_ascent_gradient_buffers(layout, output, loss);
  float* scratch =
      workspace(kernels::ascent_gradient_workspace_floats(shape, loss.replicas, loss.batch));
  kernels::ascent_gradient(shape, loss, params, input, input_replica_stride, hidden, output,
                           grad_params, scratch, block_tickets(loss.replicas), stream_);
}

void CudaBackend::cql_loss(const CqlArgs& args) {
  args.validate();
  require_replicas("cql_loss", args.replicas);
  kernels::cql_loss(args, stream_);
}

void CudaBackend::behavior_cloning_loss(const BehaviorCloningArgs& args) {
  args.validate();
  require_replicas("behavior_cloning_loss", args.replicas);
  kernels::behavior_cloning_loss(args, stream_);
}

void CudaBackend::optidice_loss(const OptiDiceArgs& args) {
  args.validate();
  require_replicas("optidice_loss", args.replicas);
  kernels::optidice_loss(args, stream_);
}

void CudaBackend::adam_step(const AdamArgs& args) {
  args.validate();
  require_replicas("adam_step", args.replicas);
  kernels::adam_step(args, block_tickets(1), stream_);
}

void CudaBackend::sample_transitions(const DatasetView& data, const SampleArgs& args) {
  args.validate(data);
  require_replicas("sample_transitions", args.replicas);
  kernels::sample_transitions(data, args, stream_);
}

void CudaBackend::increment(std::int64_t* counter) {
  require_pointer("increment", "counter", counter);
  kernels::increment_counter(counter, stream_);
}

void CudaBackend::repeat(std::string_view key, const std::function<void()>& body,
                         std::int64_t times) {
  if (times <= 0) return;
  if (capturing_) {  // nested: becomes part of the enclosing graph
    for (std::int64_t i = 0; i < times; ++i) body();
    return;
  }
  auto found = graphs_.find(key);
  if (found == graphs_.end()) {
    body();  // eager once: sizes the scratch buffers outside capture
    if (--times == 0) return;

    cudaGraph_t graph = nullptr;
    GLADIUS_CUDA_CHECK(cudaStreamBeginCapture(stream_, cudaStreamCaptureModeThreadLocal));
    capturing_ = true;
    try {
      body();
    } catch (...) {
      capturing_ = false;
      cudaStreamEndCapture(stream_, &graph);  // leave the stream usable
      if (graph != nullptr) cudaGraphDestroy(graph);
      cudaGetLastError();
      throw;
    }
    capturing_ = false;
    GLADIUS_CUDA_CHECK(cudaStreamEndCapture(stream_, &graph));
    cudaGraphExec_t exec = nullptr;
    const cudaError_t status = cudaGraphInstantiate(&exec, graph, 0);
    cudaGraphDestroy(graph);
    GLADIUS_CUDA_CHECK(status);
    found = graphs_.emplace(std::string(key), exec).first;
  }
  for (std::int64_t i = 0; i < times; ++i)
    GLADIUS_CUDA_CHECK(cudaGraphLaunch(found->second, stream_));
}

std::unique_ptr<Backend> make_cuda_backend(int device) {
  return std::make_unique<CudaBackend>(device);
}

bool cuda_available() {
  int count = 0;
  if (cudaGetDeviceCount(&count) != cudaSuccess) {
    cudaGetLastError();  // clear the error so later runtime calls start clean
    return false;
  }
  if (count == 0) return false;
  cudaDeviceProp prop{};
  if (cudaGetDeviceProperties(&prop, 0) != cudaSuccess) return false;
  return prop.major >= 9;
}

}  // namespace gladius

#endif  // GLADIUS_HAVE_CUDA
