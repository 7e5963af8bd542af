// The CPU backend: the Backend operations on host memory with the Eigen reference kernels.
// Replicas are independent, so they run in parallel over OpenMP threads; a single replica
// lets Eigen's matrix products use the threads instead.
#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>

#include "gladius/adam.hpp"
#include "gladius/backend.hpp"
#include "gladius/philox.hpp"
#include "host/cpu/cql_reference.hpp"
#include "host/cpu/mlp_reference.hpp"
#include "host/cpu/optidice_reference.hpp"
#include "host/cpu/soft_bellman_reference.hpp"

namespace gladius {
namespace {

constexpr std::ptrdiff_t kParallelAdamFloats = 1 << 16;

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("cpu backend: ") + what);
}

class CpuBackend final : public Backend {
 public:
  explicit CpuBackend(int threads) : threads_(threads > 0 ? threads : omp_get_max_threads()) {
    Eigen::setNbThreads(threads_);
  }

  BackendKind kind() const override { return BackendKind::kCpu; }
  std::string name() const override {
    return "cpu (Eigen, " + std::to_string(threads_) + " threads)";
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
    for_replicas(replicas, [&](int r) {
      cpu::mlp_forward_reference<float>(layout, rows, params + r * layout.stride(),
                                        input + r * input_replica_stride,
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
    for_replicas(replicas, [&](int r) {
      cpu::mlp_backward_reference<float>(
          layout, rows, params + r * layout.stride(), input + r * input_replica_stride,
          hidden + r * hidden_stride, grad_output + r * out_stride,
          grad_params + r * layout.stride(),
          grad_input == nullptr ? nullptr : grad_input + r * in_stride);
    });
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
    const auto n = static_cast<std::ptrdiff_t>(a.stride);
    for (int r = 0; r < a.replicas; ++r) {
      const StepSize& s = a.step_size[r];
      const float lr = scheduled_step_size(s.c1, s.c2, s.inverse_time, clock);
      const std::size_t base = r * a.stride;
      // Threads pay off only for large buffers; small networks stay on one.
      const int threads = n >= kParallelAdamFloats ? threads_ : 1;
#pragma omp parallel for num_threads(threads) schedule(static)
      for (std::ptrdiff_t i = 0; i < n; ++i) {
        const std::size_t k = base + static_cast<std::size_t>(i);
        adam_update<float>(a.params[k], a.m[k], a.v[k], a.grads[k], lr, a.config.beta1,
                           a.config.beta2, a.config.eps, bias1, bias2, s.grad_clip, s.weight_decay);
      }
    }
    *a.step = t;
  }

  void sample_transitions(const DatasetView& d, const SampleArgs& a) override {
    a.validate(d);
    const std::size_t dim = static_cast<std::size_t>(d.obs_dim);
    const std::size_t batch = static_cast<std::size_t>(a.batch);
    const SampleLayout layout = a.layout(d.obs_dim);
    const std::int64_t iteration = *a.iteration;
    for (int r = 0; r < a.replicas; ++r) {
      float* pair = a.obs_pair + static_cast<std::size_t>(r) * layout.replica_floats();
      for (int j = 0; j < a.streams; ++j) {
        float* s = pair + layout.obs_row(j) * dim;
        float* s_next = pair + layout.next_obs_row(j) * dim;
        const std::size_t meta = layout.meta_offset(j, r, a.replicas);
        const auto stream = static_cast<std::uint32_t>(a.stream + static_cast<std::uint32_t>(j));
        for (std::size_t i = 0; i < batch; ++i) {
          const std::size_t k =
              sample_index(a.seeds[r], iteration, stream, static_cast<std::uint32_t>(i),
                           static_cast<std::uint32_t>(d.size));
          std::memcpy(s + i * dim, d.obs + k * dim, dim * sizeof(float));
          std::memcpy(s_next + i * dim, d.next_obs + k * dim, dim * sizeof(float));
          a.action[meta + i] = d.action[k];
          a.reward[meta + i] = d.reward[k];
          a.mask[meta + i] = d.mask[k];
        }
      }
    }
  }

  void increment(std::int64_t* counter) override {
    ++*counter;
  }

  void repeat(std::string_view /*key*/, const std::function<void()>& body,
              std::int64_t times) override {
    for (std::int64_t i = 0; i < times; ++i) body();
  }

 private:
  void release(void* data) noexcept override {
    std::free(data);
  }

  template <class F>
  void for_replicas(int replicas, const F& f) {
    if (replicas == 1 || threads_ == 1) {
      for (int r = 0; r < replicas; ++r) f(r);
      return;
    }
#pragma omp parallel for num_threads(threads_) schedule(static)
    for (int r = 0; r < replicas; ++r) f(r);
  }

  int threads_;
};

}  // namespace

std::unique_ptr<Backend> make_cpu_backend(int threads) {
  return std::make_unique<CpuBackend>(threads);
}

}  // namespace gladius
