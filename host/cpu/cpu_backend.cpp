// The CPU backend: the Backend operations on host memory (docs/DESIGN.md §2.2, §4). Every
// operation is a set of tasks on one persistent thread pool (thread_pool.hpp): the MLP passes
// run chunks of rows through all layers with no barrier between layers (mlp_chunks.hpp), on a
// register-blocked product chosen for the CPU at construction (gemm_kernels.hpp: AVX2 + FMA, or
// plain C++); the ξ step is one pass of forward, loss and backward per chunk; replicas are tasks
// beside the chunks. No operation allocates once its buffers have reached their size.
#include <omp.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/adam.hpp"
#include "gladius/backend.hpp"
#include "gladius/philox.hpp"
#include "gladius/soft_bellman.hpp"
#include "host/cpu/adam_kernels.hpp"
#include "host/cpu/behavior_cloning_reference.hpp"
#include "host/cpu/cql_reference.hpp"
#include "host/cpu/gemm_kernels.hpp"
#include "host/cpu/mlp_chunks.hpp"
#include "host/cpu/optidice_reference.hpp"
#include "host/cpu/soft_bellman_reference.hpp"
#include "host/cpu/thread_pool.hpp"

namespace gladius {
namespace {

// Adam's floats per task: small networks take one task (no hand-off), large ones spread.
constexpr std::size_t kAdamFloatsPerTask = 1 << 16;
// Floats of a gradient per reduce task.
constexpr std::size_t kReduceFloatsPerTask = 4096;
// At most this many weight-gradient slices exist at once; more replicas run in groups.
constexpr int kMaxSlices = 256;

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("cpu backend: ") + what);
}

class CpuBackend final : public Backend {
 public:
  // threads = 0: OpenMP's default, the cores this process may run on (or OMP_NUM_THREADS).
  explicit CpuBackend(int threads)
      : threads_(threads > 0 ? threads : std::max(1, omp_get_max_threads())),
        pool_(threads_),
        gemm_(cpu::best_gemm()),
        adam_(cpu::best_adam()),
        scratch_(static_cast<std::size_t>(threads_)) {}

  BackendKind kind() const override { return BackendKind::kCpu; }
  std::string name() const override {
    return std::string("cpu (") + (cpu::cpu_has_avx2_fma() ? "AVX2 + FMA" : "portable") + ", " +
           std::to_string(threads_) + " threads)";
  }

  DeviceBuffer allocate(std::size_t bytes) override {
    constexpr std::size_t kAlign = 64;
    const std::size_t rounded = (bytes + kAlign - 1) / kAlign * kAlign;
    void* data = std::aligned_alloc(kAlign, rounded == 0 ? kAlign : rounded);
    if (data == nullptr) throw std::bad_alloc();
    return DeviceBuffer(this, data, bytes);
  }
  void copy_to_device(void* dst, const void* src, std::size_t bytes) override {
    if (bytes != 0) std::memcpy(dst, src, bytes);
  }
  void copy_to_host(void* dst, const void* src, std::size_t bytes) override {
    if (bytes != 0) std::memcpy(dst, src, bytes);
  }
  void fill_zero(void* dst, std::size_t bytes) override {
    if (bytes != 0) std::memset(dst, 0, bytes);
  }
  void copy_device(void* dst, const void* src, std::size_t bytes) override {
    if (bytes != 0) std::memcpy(dst, src, bytes);
  }
  void add_to(float* dst, const float* src, std::size_t count) override {
    for (std::size_t i = 0; i < count; ++i) dst[i] += src[i];
  }
  void synchronize() override {}

  void mlp_forward(const MlpLayout& layout, int replicas, int rows, const float* params,
                   const float* input, std::size_t input_replica_stride, float* hidden,
                   float* output) override {
    require(replicas > 0 && rows > 0, "mlp_forward needs replicas > 0 and rows > 0");
    require(params && input && output && (hidden || layout.hidden_total() == 0),
            "mlp_forward got a null array");
    const std::size_t hidden_stride = static_cast<std::size_t>(rows) * layout.hidden_total();
    const std::size_t out_stride = static_cast<std::size_t>(rows) * layout.spec().output_dim;
    pack(layout, replicas, params, /*backward=*/false, false);
    const int chunks = cpu::chunk_count(rows);
    pool_.run(replicas * chunks, [&](int task, int /*thread*/) {
      const int r = task / chunks, c = task % chunks;
      const int row0 = c * cpu::kChunkRows;
      cpu::forward_chunk(gemm_, layout, packed_[r], params + r * layout.stride(), rows, row0,
                         std::min(cpu::kChunkRows, rows - row0), input + r * input_replica_stride,
                         hidden + r * hidden_stride, output + r * out_stride);
    });
  }

  void mlp_backward(const MlpLayout& layout, int replicas, int rows, const float* params,
                    const float* input, std::size_t input_replica_stride, const float* hidden,
                    const float* grad_output, float* grad_params, float* grad_input) override {
    require(replicas > 0 && rows > 0, "mlp_backward needs replicas > 0 and rows > 0");
    require(params && input && grad_output && grad_params && (hidden || layout.hidden_total() == 0),
            "mlp_backward got a null array");
    const std::size_t hidden_stride = static_cast<std::size_t>(rows) * layout.hidden_total();
    const std::size_t out_stride = static_cast<std::size_t>(rows) * layout.spec().output_dim;
    const std::size_t in_stride = static_cast<std::size_t>(rows) * layout.spec().input_dim;
    pack(layout, replicas, params, /*backward=*/true, grad_input != nullptr);
    backward_passes(layout, replicas, rows, grad_params,
                    [&](int r, int row0, int count, float* slice, cpu::ChunkScratch& s) {
                      cpu::backward_chunk(
                          gemm_, layout, packed_[r], params + r * layout.stride(), rows, row0,
                          count, input + r * input_replica_stride, hidden + r * hidden_stride,
                          grad_output + r * out_stride, slice,
                          grad_input == nullptr ? nullptr : grad_input + r * in_stride, s);
                    });
  }

  // Forward, ascent loss and backward of each chunk in one task (the composition of the
  // default, with the same numbers: the loss rows are summed in row order as ascent_batch does).
  void ascent_gradient(const MlpLayout& layout, const float* params, const float* input,
                       std::size_t input_replica_stride, float* hidden, float* output,
                       const AscentArgs& a, float* grad_params) override {
    require_ascent_gradient_buffers(layout, output, a);
    a.validate();
    require(params && input && output && grad_params && (hidden || layout.hidden_total() == 0),
            "ascent_gradient got a null array");
    const int replicas = a.replicas, rows = a.batch;
    const std::size_t width = static_cast<std::size_t>(a.actions);
    const std::size_t rows_z = static_cast<std::size_t>(rows);
    const std::size_t hidden_stride = rows_z * layout.hidden_total();
    const std::size_t q_next_stride =
        a.q_next_replica_stride != 0 ? a.q_next_replica_stride : rows_z * width;
    pack(layout, replicas, params, /*backward=*/true, false);
    row_losses_.resize(static_cast<std::size_t>(replicas) * rows_z);
    const float scale = 1.0f / static_cast<float>(rows);
    backward_passes(layout, replicas, rows, grad_params,
                    [&](int r, int row0, int count, float* slice, cpu::ChunkScratch& s) {
                      const float* x = input + r * input_replica_stride;
                      float* h = hidden + r * hidden_stride;
                      float* xi = output + r * rows_z * width;
                      cpu::forward_chunk(gemm_, layout, packed_[r], params + r * layout.stride(),
                                         rows, row0, count, x, h, xi);
                      const float* q_next = a.q_next + r * q_next_stride;
                      const std::int32_t* action = a.action + r * rows_z;
                      const float* mask = a.mask + r * rows_z;
                      float* grad_xi = a.grad_xi + r * rows_z * width;
                      float* losses = row_losses_.data() + r * rows_z;
                      for (int i = row0; i < row0 + count; ++i) {
                        const std::size_t row = static_cast<std::size_t>(i) * width;
                        losses[i] = ascent_row<float>(q_next + row, xi + row, a.actions, action[i],
                                                      mask[i], a.lambda[r], scale, grad_xi + row);
                      }
                      cpu::backward_chunk(gemm_, layout, packed_[r], params + r * layout.stride(),
                                          rows, row0, count, x, h, grad_xi, slice, nullptr, s);
                    });
    for (int r = 0; r < replicas; ++r) {
      float loss = 0;
      const float* losses = row_losses_.data() + r * rows_z;
      for (std::size_t i = 0; i < rows_z; ++i) loss += losses[i];
      float* m = a.metrics + r * kNumMetrics;
      m[kAscentLossSum] += loss * scale;
      m[kAscentSteps] += 1.0f;
    }
  }

  void soft_bellman_descent(const DescentArgs& a) override {
    a.validate();
    const std::size_t rows = static_cast<std::size_t>(a.batch);
    const std::size_t width = static_cast<std::size_t>(a.actions);
    for_replicas(a.replicas, [&](int r) {
      const auto result = cpu::descent_batch<float>(
          a.batch, a.actions, a.gamma, a.lambda[r], a.q + r * 2 * rows * width,
          a.xi + r * rows * width, a.action + r * rows, a.reward + r * rows, a.mask + r * rows,
          a.grad_q + r * 2 * rows * width, a.shape != nullptr ? a.shape[r] : DescentShape{});
      float* m = a.metrics + r * kNumMetrics;
      m[kDescentLossSum] += result.loss;
      m[kMeanQSum] += result.mean_q;
      m[kDescentSteps] += 1.0f;
      m[kTdTermSum] += result.td;
      m[kDebiasTermSum] += result.debias;
      m[kNegativeRowsSum] += result.negative;
      m[kMaxAbsQ] = std::max(m[kMaxAbsQ], result.max_abs_q);
    });
  }

  void soft_bellman_ascent(const AscentArgs& a) override {
    a.validate();
    const std::size_t rows = static_cast<std::size_t>(a.batch);
    const std::size_t width = static_cast<std::size_t>(a.actions);
    const std::size_t q_next_stride =
        a.q_next_replica_stride != 0 ? a.q_next_replica_stride : rows * width;
    for_replicas(a.replicas, [&](int r) {
      const float loss = cpu::ascent_batch<float>(
          a.batch, a.actions, a.lambda[r], a.q_next + r * q_next_stride, a.xi + r * rows * width,
          a.action + r * rows, a.mask + r * rows, a.grad_xi + r * rows * width);
      float* m = a.metrics + r * kNumMetrics;
      m[kAscentLossSum] += loss;
      m[kAscentSteps] += 1.0f;
    });
  }

  void cql_loss(const CqlArgs& a) override {
    a.validate();
    const std::size_t rows = static_cast<std::size_t>(a.batch);
    const std::size_t block = rows * static_cast<std::size_t>(a.actions);
    for_replicas(a.replicas, [&](int r) {
      const auto result = cpu::cql_batch<float>(
          a.batch, a.actions, a.gamma, a.alpha, a.q + r * block, a.q_next + r * block,
          a.q_target_next + r * block, a.action + r * rows, a.reward + r * rows, a.mask + r * rows,
          a.grad_q + r * block);
      float* m = a.metrics + r * kNumMetrics;
      m[kDescentLossSum] += result.loss;
      m[kMeanQSum] += result.mean_q;
      m[kDescentSteps] += 1.0f;
      m[kAscentLossSum] += result.conservative;
      m[kAscentSteps] += 1.0f;
    });
  }

  void behavior_cloning_loss(const BehaviorCloningArgs& a) override {
    a.validate();
    const std::size_t rows = static_cast<std::size_t>(a.batch);
    const std::size_t block = rows * static_cast<std::size_t>(a.actions);
    for_replicas(a.replicas, [&](int r) {
      a.loss_sum[r] += cpu::behavior_cloning_batch<float>(
          a.batch, a.actions, a.logits + r * block, a.action + r * rows, a.grad_logits + r * block);
    });
  }

  void optidice_loss(const OptiDiceArgs& a) override {
    a.validate();
    const std::size_t rows = static_cast<std::size_t>(a.batch);
    const std::size_t block = rows * static_cast<std::size_t>(a.actions);
    for_replicas(a.replicas, [&](int r) {
      const auto result = cpu::optidice_batch<float>(
          a.batch, a.actions, a.gamma, a.alpha, a.nu + r * 2 * rows, a.nu_init + r * rows,
          a.e + r * block, a.logits + r * block, a.action + r * rows, a.reward + r * rows,
          a.mask + r * rows, a.grad_nu + r * 2 * rows, a.grad_nu_init + r * rows,
          a.grad_e + r * block, a.grad_logits + r * block);
      float* m = a.metrics + r * kNumMetrics;
      m[kDescentLossSum] += result.nu_loss;
      m[kMeanQSum] += result.mean_nu;
      m[kDescentSteps] += 1.0f;
      m[kAscentLossSum] += result.w_loss;
      m[kAscentSteps] += 1.0f;
    });
  }

  void adam_step(const AdamArgs& a) override {
    a.validate();
    const long long t = *a.step + 1;
    const long long clock = *a.schedule_clock + 1;
    const float bias1 = adam_bias_correction(a.config.beta1, t);
    const float bias2 = adam_bias_correction(a.config.beta2, t);
    const std::size_t pieces = (a.stride + kAdamFloatsPerTask - 1) / kAdamFloatsPerTask;
    pool_.run(a.replicas * static_cast<int>(pieces), [&](int task, int /*thread*/) {
      const int r = task / static_cast<int>(pieces);
      const std::size_t begin =
          static_cast<std::size_t>(task % static_cast<int>(pieces)) * kAdamFloatsPerTask;
      const StepSize& s = a.step_size[r];
      const std::size_t k = r * a.stride + begin;
      cpu::AdamRange range;
      range.params = a.params + k;
      range.m = a.m + k;
      range.v = a.v + k;
      range.grads = a.grads + k;
      range.count = std::min(kAdamFloatsPerTask, a.stride - begin);
      range.lr = scheduled_step_size(s.c1, s.c2, s.inverse_time, clock);
      range.beta1 = a.config.beta1;
      range.beta2 = a.config.beta2;
      range.eps = a.config.eps;
      range.bias1 = bias1;
      range.bias2 = bias2;
      range.grad_clip = s.grad_clip;
      range.weight_decay = s.weight_decay;
      adam_(range);
    });
    *a.step = t;
  }

  void sample_transitions(const DatasetView& d, const SampleArgs& a) override {
    a.validate(d);
    const std::size_t dim = static_cast<std::size_t>(d.obs_dim);
    const std::size_t batch = static_cast<std::size_t>(a.batch);
    const SampleLayout layout = a.layout(d.obs_dim);
    const std::int64_t iteration = *a.iteration;
    const std::size_t streams = static_cast<std::size_t>(a.streams);
    const std::size_t replicas = static_cast<std::size_t>(a.replicas);
    sample_rows_.resize(replicas * streams * batch);
    pool_.run(static_cast<int>(replicas * streams), [&](int task, int /*thread*/) {
      const int r = task / a.streams;
      const int j = task % a.streams;
      float* pair = a.obs_pair + static_cast<std::size_t>(r) * layout.replica_floats();
      float* s = pair + layout.obs_row(j) * dim;
      float* s_next = pair + layout.next_obs_row(j) * dim;
      const std::size_t meta = layout.meta_offset(j, r, a.replicas);
      const auto stream = static_cast<std::uint32_t>(a.stream + static_cast<std::uint32_t>(j));
      // The indices first, then the gather with the rows a few draws ahead already requested:
      // the dataset is far larger than the caches, so each row is a cache miss, and prefetching
      // lets the misses overlap instead of queueing one behind another.
      std::uint32_t* rows = sample_rows_.data() + static_cast<std::size_t>(task) * batch;
      for (std::size_t i = 0; i < batch; ++i) {
        rows[i] = sample_index(a.seeds[r], iteration, stream, static_cast<std::uint32_t>(i),
                               static_cast<std::uint32_t>(d.size));
      }
      constexpr std::size_t kAhead = 16;
      for (std::size_t i = 0; i < batch; ++i) {
        if (i + kAhead < batch) {
          const std::size_t ahead = rows[i + kAhead];
          __builtin_prefetch(d.obs + ahead * dim);
          __builtin_prefetch(d.next_obs + ahead * dim);
          __builtin_prefetch(d.action + ahead);
          __builtin_prefetch(d.reward + ahead);
          __builtin_prefetch(d.mask + ahead);
        }
        const std::size_t k = rows[i];
        std::copy_n(d.obs + k * dim, dim, s + i * dim);
        std::copy_n(d.next_obs + k * dim, dim, s_next + i * dim);
        a.action[meta + i] = d.action[k];
        a.reward[meta + i] = d.reward[k];
        a.mask[meta + i] = d.mask[k];
      }
    });
  }

  void increment(std::int64_t* counter) override { ++*counter; }

  void repeat(std::string_view /*key*/, const std::function<void()>& body,
              std::int64_t times) override {
    for (std::int64_t i = 0; i < times; ++i) body();
  }

 private:
  void release(void* data) noexcept override { std::free(data); }

  // Replicas are pool tasks; one replica runs on the calling thread.
  template <class F>
  void for_replicas(int replicas, const F& f) {
    pool_.run(replicas, [&](int r, int /*thread*/) { f(r); });
  }

  // Packs every replica's weights for the next pass (one task per replica).
  void pack(const MlpLayout& layout, int replicas, const float* params, bool backward,
            bool first_layer) {
    if (packed_.size() < static_cast<std::size_t>(replicas)) packed_.resize(replicas);
    pool_.run(replicas, [&](int r, int /*thread*/) {
      const float* p = params + r * layout.stride();
      packed_[r].pack_forward(layout, p);
      if (backward) packed_[r].pack_backward(layout, p, first_layer);
    });
  }

  // Runs chunk(r, row0, count, slice, scratch) for every chunk of every replica, each writing
  // the chunk's gradient slice, then reduces each replica's slices in chunk order into
  // grad_params (replica r at r * stride). Replicas go in groups so that at most kMaxSlices
  // slices exist at once.
  template <class Chunk>
  void backward_passes(const MlpLayout& layout, int replicas, int rows, float* grad_params,
                       const Chunk& chunk) {
    const std::size_t stride = layout.stride();
    const int chunks = cpu::chunk_count(rows);
    const int group = std::max(1, std::min(replicas, kMaxSlices / chunks));
    const std::size_t slice_floats = static_cast<std::size_t>(group) * chunks * stride;
    if (slices_.size() < slice_floats) slices_.resize(slice_floats);
    for (auto& s : scratch_) s.reserve_for(layout);
    const int pieces = static_cast<int>((stride + kReduceFloatsPerTask - 1) / kReduceFloatsPerTask);
    for (int first = 0; first < replicas; first += group) {
      const int n = std::min(group, replicas - first);
      pool_.run(n * chunks, [&](int task, int thread) {
        const int g = task / chunks, c = task % chunks;
        const int row0 = c * cpu::kChunkRows;
        chunk(first + g, row0, std::min(cpu::kChunkRows, rows - row0),
              slices_.data() + static_cast<std::size_t>(task) * stride, scratch_[thread]);
      });
      pool_.run(n * pieces, [&](int task, int /*thread*/) {
        const int g = task / pieces;
        const std::size_t begin = static_cast<std::size_t>(task % pieces) * kReduceFloatsPerTask;
        cpu::reduce_slices(slices_.data() + static_cast<std::size_t>(g) * chunks * stride, chunks,
                           stride, begin, std::min(stride, begin + kReduceFloatsPerTask),
                           grad_params + static_cast<std::size_t>(first + g) * stride);
      });
    }
  }

  int threads_;
  cpu::ThreadPool pool_;
  cpu::GemmFunction gemm_;
  cpu::AdamFunction adam_;
  std::vector<cpu::ChunkScratch> scratch_;  // one per pool thread
  std::vector<cpu::PackedWeights> packed_;  // one per replica
  std::vector<float> slices_;               // weight-gradient slices of a backward
  std::vector<float> row_losses_;           // the ascent loss of every row
  std::vector<std::uint32_t> sample_rows_;  // the sampler's dataset rows
};

}  // namespace

std::unique_ptr<Backend> make_cpu_backend(int threads) {
  return std::make_unique<CpuBackend>(threads);
}

}  // namespace gladius
