// The Backend: coarse, stream-ordered operations on device-resident arrays (docs/DESIGN.md §2).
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
#include "gladius/mlp.hpp"
#include "gladius/soft_bellman.hpp"

namespace gladius {

class Backend;

// Owning, move-only handle to `bytes` bytes allocated by a Backend.
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  DeviceBuffer(Backend* owner, void* data, std::size_t bytes)
      : owner_(owner), data_(data), bytes_(bytes) {}
  DeviceBuffer(DeviceBuffer&& other) noexcept { *this = std::move(other); }
  DeviceBuffer& operator=(DeviceBuffer&& other) noexcept;
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  ~DeviceBuffer();

  void* data() const { return data_; }
  std::size_t bytes() const { return bytes_; }

 private:
  Backend* owner_ = nullptr;
  void* data_ = nullptr;
  std::size_t bytes_ = 0;
};

// Typed view of a DeviceBuffer holding `size` elements of T.
template <class T>
class DeviceArray {
 public:
  DeviceArray() = default;
  DeviceArray(DeviceBuffer buffer, std::size_t size) : buffer_(std::move(buffer)), size_(size) {}
  T* data() const { return static_cast<T*>(buffer_.data()); }
  std::size_t size() const { return size_; }
  const DeviceBuffer& buffer() const { return buffer_; }

 private:
  DeviceBuffer buffer_;
  std::size_t size_ = 0;
};

// Per-replica optimizer step: the step size lr_t = c1 when constant, c1 / (c2 + t) for the
// theory's schedule (t: AdamArgs::schedule_clock + 1), and the two optional stabilisers of the
// step (gladius/adam.hpp adam_update): elementwise gradient clipping and decoupled weight decay.
struct StepSize {
  float c1 = 3e-4f;
  float c2 = 0.0f;
  std::int32_t inverse_time = 0;
  float grad_clip = 0.0f;     // > 0: each gradient value clamped to [-grad_clip, grad_clip]
  float weight_decay = 0.0f;  // > 0: p <- (1 - lr_t weight_decay) p before the Adam step
  std::int32_t pad_ = 0;
};

// Metrics accumulated on the device per replica (kNumMetrics floats each), read at log
// intervals. Descent adds its batch loss, the batch mean of Q(s)[a] and 1 step; ascent adds
// its batch loss D and 1 step. Off-GLADIUS's descent also adds the diagnostics of its loss: the
// batch means of the TD term rho(delta) and of the bias-correction term gamma^2 rho(e), the
// share of rows whose loss is negative, and keeps the largest |Q(s)[b]| seen (a running max, not
// a sum). The baselines leave those four at 0.
enum Metric : int {
  kDescentLossSum = 0,
  kMeanQSum = 1,
  kDescentSteps = 2,
  kAscentLossSum = 3,
  kAscentSteps = 4,
  kTdTermSum = 5,
  kDebiasTermSum = 6,
  kNegativeRowsSum = 7,
  kMaxAbsQ = 8,
  kNumMetrics = 9,
};

// A dataset resident in device memory: n transitions, shared by all replicas.
struct DatasetView {
  std::int64_t size = 0;
  int obs_dim = 0;
  const float* obs = nullptr;       // size x obs_dim
  const float* next_obs = nullptr;  // size x obs_dim
  const std::int32_t* action = nullptr;
  const float* reward = nullptr;
  const float* mask = nullptr;  // 1 - terminated
};

// Draw `batch` indices per replica and stream with Philox (gladius/philox.hpp: key = seeds[r],
// counter = (row, stream, *iteration)) and gather the rows, for the `streams` consecutive
// streams stream, stream + 1, ..., stream + streams - 1 (relative index j = 0 .. S - 1, S =
// streams). obs_pair holds, per replica, 2 S B rows of obs_dim floats:
//   rows [j B, (j + 1) B):                 the s rows of stream j,
//   rows [(S + (j + 1) % S) B, ... + B):   its s' rows,
// so the last stream's [s; s'] is contiguous (one forward covers both) and the s' rows of streams
// 0 .. S - 2 follow it contiguously (one forward covers all of them). With S = 1 this is [s; s'].
// action, reward and mask are stream-major: stream j of replica r at (j R + r) B.
struct SampleArgs {
  int replicas = 0;
  int batch = 0;
  const std::uint64_t* seeds = nullptr;     // R
  const std::int64_t* iteration = nullptr;  // one counter
  std::uint32_t stream = 0;
  float* obs_pair = nullptr;       // R x 2 S B x obs_dim
  std::int32_t* action = nullptr;  // S x R x B
  float* reward = nullptr;         // S x R x B
  float* mask = nullptr;           // S x R x B
  int streams = 1;                 // S >= 1
};

// Descent loss-and-gradient (docs/DESIGN.md section 1) for R x B transitions.
struct DescentArgs {
  int replicas = 0;
  int batch = 0;
  int actions = 0;
  float gamma = 0.99f;
  const float* lambda = nullptr;         // R
  const DescentShape* shape = nullptr;   // R; null: the paper's loss for every replica
  const float* q = nullptr;              // R x 2B x A: Q(s) rows then Q(s') rows
  const float* xi = nullptr;             // R x B x A: xi(s)
  const std::int32_t* action = nullptr;  // R x B
  const float* reward = nullptr;         // R x B
  const float* mask = nullptr;           // R x B
  float* grad_q = nullptr;               // R x 2B x A, overwritten (already divided by B)
  float* metrics = nullptr;              // R x kNumMetrics, accumulated
};

// Ascent (xi-regression) loss-and-gradient: D = mean (m V(s') - xi(s)[a])^2.
struct AscentArgs {
  int replicas = 0;
  int batch = 0;
  int actions = 0;
  const float* lambda = nullptr;         // R
  const float* q_next = nullptr;         // R blocks of B x A: Q(s')
  const float* xi = nullptr;             // R x B x A: xi(s)
  const std::int32_t* action = nullptr;  // R x B
  const float* mask = nullptr;           // R x B
  float* grad_xi = nullptr;              // R x B x A, overwritten (already divided by B)
  float* metrics = nullptr;              // R x kNumMetrics, accumulated
  // Floats from one replica's q_next block to the next; 0 means B x A (packed).
  std::size_t q_next_replica_stride = 0;
};

// Discrete-CQL loss-and-gradient (gladius/cql.hpp) for R x B transitions. Metrics: descent
// adds the batch loss (TD + alpha * conservative), the batch mean of Q(s)[a] and 1 step;
// ascent adds the conservative term alone and 1 step, so the logs show both.
struct CqlArgs {
  int replicas = 0;
  int batch = 0;
  int actions = 0;
  float gamma = 0.99f;
  float alpha = 1.0f;
  const float* q = nullptr;              // R x B x A: online Q(s)
  const float* q_next = nullptr;         // R x B x A: online Q(s'), picks argmax
  const float* q_target_next = nullptr;  // R x B x A: target Q(s'), values it
  const std::int32_t* action = nullptr;  // R x B
  const float* reward = nullptr;         // R x B
  const float* mask = nullptr;           // R x B
  float* grad_q = nullptr;               // R x B x A: w.r.t. Q(s), overwritten (already / B)
  float* metrics = nullptr;              // R x kNumMetrics, accumulated
};

// OptiDICE loss-and-gradient (gladius/optidice.hpp) for R x B transitions and R x B initial
// states. Metrics: descent adds the nu loss, the batch mean of nu(s) (in the mean-Q slot) and
// 1 step; ascent adds the w-network regression loss and 1 step.
struct OptiDiceArgs {
  int replicas = 0;
  int batch = 0;
  int actions = 0;
  float gamma = 0.99f;
  float alpha = 1.0f;
  const float* nu = nullptr;             // R x 2B: nu(s) rows then nu(s') rows
  const float* nu_init = nullptr;        // R x B: nu(s0)
  const float* e = nullptr;              // R x B x A: the w network's e_phi(s)
  const float* logits = nullptr;         // R x B x A: the policy network's logits(s)
  const std::int32_t* action = nullptr;  // R x B
  const float* reward = nullptr;         // R x B
  const float* mask = nullptr;           // R x B
  float* grad_nu = nullptr;              // R x 2B, overwritten (already / B)
  float* grad_nu_init = nullptr;         // R x B, overwritten
  float* grad_e = nullptr;               // R x B x A, overwritten
  float* grad_logits = nullptr;          // R x B x A, overwritten
  float* metrics = nullptr;              // R x kNumMetrics, accumulated
};

// One Adam step (Kingma & Ba, with bias correction) over R x stride floats. Reads the
// network's step counter t0 = *step, uses t = t0 + 1 for the bias correction, and leaves
// *step = t0 + 1. The step-size schedule runs on its own clock, the ascent-descent iteration
// (paper Algorithm 1 indexes both tau_1,t and tau_2,t by the iteration t): lr = c1, or
// c1 / (c2 + *schedule_clock + 1). Keeping xi's schedule on the iteration clock (not on its
// xi_steps-times-faster step count) keeps xi faster than Q, which the saddle point needs.
struct AdamArgs {
  int replicas = 0;
  std::size_t stride = 0;
  float* params = nullptr;
  const float* grads = nullptr;
  float* m = nullptr;
  float* v = nullptr;
  const StepSize* step_size = nullptr;  // R
  AdamConfig config;
  std::int64_t* step = nullptr;                  // one counter
  const std::int64_t* schedule_clock = nullptr;  // one counter: iterations completed
};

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

// The CPU backend (Eigen; OpenMP threads). `threads` = 0 uses OpenMP's default (all cores, or
// OMP_NUM_THREADS).
std::unique_ptr<Backend> make_cpu_backend(int threads = 0);
// The CUDA backend on `device`; throws std::runtime_error when gladius was built without CUDA
// or no usable GPU is present (the message says which).
std::unique_ptr<Backend> make_cuda_backend(int device = 0);
// "cpu" or "cuda"; throws std::invalid_argument for anything else.
std::unique_ptr<Backend> make_backend(std::string_view name);
// True when a CUDA device is usable by this build.
bool cuda_available();

}  // namespace gladius
