// Helpers of the GPU suite: skip without a device, fresh random inputs, host <-> backend
// copies, and the norm-wise relative error that every CUDA-vs-CPU comparison uses.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/mlp.hpp"

// Skips the current test, visibly, when this build or machine has no usable CUDA device.
#define GLADIUS_REQUIRE_CUDA()                                                              \
  do {                                                                                      \
    if (!::gladius::cuda_available())                                                       \
      GTEST_SKIP() << "no CUDA device: gladius::cuda_available() is false (needs an sm_90 " \
                      "GPU and a CUDA build)";                                              \
  } while (0)

namespace gladius::gpu_test {

// A fresh seed per call (printed by the tests with SCOPED_TRACE so a failure reproduces).
inline std::uint64_t fresh_seed() {
  static std::random_device device;
  return (std::uint64_t(device()) << 32) ^ device();
}

// The fixture of a CUDA-against-CPU test: both backends and a fresh seed (print it with
// SCOPED_TRACE); skips, visibly, without a usable CUDA device. Base: ::testing::Test or
// ::testing::TestWithParam<...>.
template <class Base = ::testing::Test>
class CudaVsCpu : public Base {
 protected:
  void SetUp() override {
    GLADIUS_REQUIRE_CUDA();
    cuda_ = make_cuda_backend(0);
    cpu_ = make_cpu_backend();
    seed_ = fresh_seed();
  }
  std::unique_ptr<Backend> cuda_, cpu_;
  std::uint64_t seed_ = 0;
};

inline std::vector<float> random_floats(std::size_t n, std::mt19937_64& rng, float lo = -1.0f,
                                        float hi = 1.0f) {
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = dist(rng);
  return v;
}

// The per-row data of `rows` random transitions: masks (1 - terminated, 10% terminal) and actions
// uniform over [0, actions), drawn row by row.
struct RandomTransitions {
  std::vector<float> mask;
  std::vector<std::int32_t> action;
};

inline RandomTransitions random_transitions(std::size_t rows, int actions, std::mt19937_64& rng) {
  RandomTransitions t;
  std::bernoulli_distribution terminal(0.1);
  std::uniform_int_distribution<int> pick(0, actions - 1);
  for (std::size_t i = 0; i < rows; ++i) {
    t.mask.push_back(terminal(rng) ? 0.0f : 1.0f);
    t.action.push_back(pick(rng));
  }
  return t;
}

// Per-replica temperatures, cycling through 1, 0.1, 0.01, 3 and 0.5.
inline std::vector<float> replica_lambdas(int replicas) {
  const float lambdas[] = {1.0f, 0.1f, 0.01f, 3.0f, 0.5f};
  std::vector<float> out;
  for (int r = 0; r < replicas; ++r) out.push_back(lambdas[r % 5]);
  return out;
}

// Metrics that a kernel accumulates into: R x kNumMetrics values in [0, 10).
inline std::vector<float> random_metrics(int replicas, std::mt19937_64& rng) {
  return random_floats(std::size_t(replicas) * kNumMetrics, rng, 0.0f, 10.0f);
}

// Random weights (uniform, scaled by 1/sqrt(fan_in)) and biases for R replicas; padding 0.
inline std::vector<float> random_params(const MlpLayout& layout, int replicas,
                                        std::mt19937_64& rng) {
  std::vector<float> p(layout.stride() * replicas, 0.0f);
  for (int r = 0; r < replicas; ++r) {
    for (const LayerSlice& s : layout.layers()) {
      const float scale = 1.7f / std::sqrt(float(s.in));
      std::uniform_real_distribution<float> w(-scale, scale), b(-0.3f, 0.3f);
      float* base = p.data() + r * layout.stride();
      for (int i = 0; i < s.out * s.in; ++i) base[s.weight_offset + i] = w(rng);
      for (int i = 0; i < s.out; ++i) base[s.bias_offset + i] = b(rng);
    }
  }
  return p;
}

// True where float j of a replica block is padding.
inline std::vector<bool> padding_mask(const MlpLayout& layout) {
  std::vector<bool> pad(layout.stride(), true);
  for (const LayerSlice& s : layout.layers()) {
    for (int i = 0; i < s.out * s.in; ++i) pad[s.weight_offset + i] = false;
    for (int i = 0; i < s.out; ++i) pad[s.bias_offset + i] = false;
  }
  return pad;
}

template <class T>
DeviceArray<T> upload(Backend& backend, const std::vector<T>& host) {
  DeviceArray<T> array = backend.allocate_array<T>(host.size());
  backend.copy_to_device(array.data(), host.data(), host.size() * sizeof(T));
  return array;
}

template <class T>
std::vector<T> download(Backend& backend, const T* data, std::size_t n) {
  std::vector<T> host(n);
  backend.copy_to_host(host.data(), data, n * sizeof(T));
  return host;
}

template <class T>
std::vector<T> download(Backend& backend, const DeviceArray<T>& array) {
  return download(backend, array.data(), array.size());
}

// A device array of n floats, every one NaN, so an unwritten output cannot pass.
inline DeviceArray<float> poisoned(Backend& backend, std::size_t n) {
  return upload(backend, std::vector<float>(n, std::numeric_limits<float>::quiet_NaN()));
}

inline bool all_finite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

// ||a - b|| / ||b|| in float64; infinite when either side holds a NaN or Inf or sizes differ.
inline double relative_error(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size() || !all_finite(a) || !all_finite(b))
    return std::numeric_limits<double>::infinity();
  double diff = 0, ref = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
    ref += double(b[i]) * b[i];
  }
  if (ref == 0) return diff == 0 ? 0 : std::numeric_limits<double>::infinity();
  return std::sqrt(diff / ref);
}

inline bool bit_equal(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// Copy of floats [begin, begin + n) of a host vector.
inline std::vector<float> slice(const std::vector<float>& v, std::size_t begin, std::size_t n) {
  return std::vector<float>(v.begin() + begin, v.begin() + begin + n);
}

}  // namespace gladius::gpu_test
