// The CPU backend's kernels (docs/DESIGN.md §4): the register-blocked product against float64
// and against a scalar multiply-add chain, the float32 MLP against the float64 Eigen reference,
// the threaded backend against itself at other thread counts, the fused ξ step against the
// default composition, the vector Adam against the scalar one, and the thread pool.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "gladius/adam.hpp"
#include "gladius/backend.hpp"
#include "gladius/soft_bellman.hpp"
#include "host/cpu/adam_kernels.hpp"
#include "host/cpu/gemm_kernels.hpp"
#include "host/cpu/mlp_chunks.hpp"
#include "host/cpu/mlp_reference.hpp"
#include "host/cpu/thread_pool.hpp"
#include "tests/cpu/core/test_support.hpp"

namespace gladius {
namespace {

using test::random_vector;

struct GemmCase {
  int m, n, k;
  bool a_transposed;
  cpu::Epilogue epilogue;
};

// C in float64 from the same float inputs, by the definition of each epilogue.
std::vector<double> gemm_expected(const GemmCase& c, const std::vector<float>& a,
                                  const std::vector<float>& b, const std::vector<float>& bias,
                                  const std::vector<float>& mask) {
  std::vector<double> out(static_cast<std::size_t>(c.m) * c.n);
  for (int i = 0; i < c.m; ++i) {
    for (int j = 0; j < c.n; ++j) {
      double s = 0;
      for (int k = 0; k < c.k; ++k) {
        const double aik = c.a_transposed ? a[k * c.m + i] : a[i * c.k + k];
        s += aik * b[k * c.n + j];
      }
      if (c.epilogue == cpu::Epilogue::kBias || c.epilogue == cpu::Epilogue::kBiasRelu)
        s += bias[j];
      if (c.epilogue == cpu::Epilogue::kBiasRelu) s = std::max(s, 0.0);
      if (c.epilogue == cpu::Epilogue::kReluMask) s *= mask[i * c.n + j] > 0 ? 1.0 : 0.0;
      out[i * c.n + j] = s;
    }
  }
  return out;
}

// B packed, or (in_place, N a multiple of 8) read where it lies.
std::vector<float> run_gemm(cpu::GemmFunction gemm, const GemmCase& c, const std::vector<float>& a,
                            const std::vector<float>& b, const std::vector<float>& bias,
                            const std::vector<float>& mask, bool in_place = false) {
  std::vector<float> packed(cpu::packed_panel_floats(c.k, c.n), -1.0f);
  cpu::pack_panels(b.data(), c.n, false, c.k, c.n, packed.data());
  // One spare float past C: a write beyond the last column would change it.
  std::vector<float> out(static_cast<std::size_t>(c.m) * c.n + 1, 7.0f);
  cpu::GemmArgs g;
  g.m = c.m;
  g.n = c.n;
  g.k = c.k;
  g.a = a.data();
  g.a_row = c.a_transposed ? 1 : c.k;
  g.a_col = c.a_transposed ? c.m : 1;
  if (in_place) {
    g.row_major_layout(b.data(), c.n);
  } else {
    g.packed_layout(packed.data());
  }
  g.c = out.data();
  g.ldc = c.n;
  g.epilogue = c.epilogue;
  g.bias = bias.data();
  g.mask = mask.data();
  g.ldmask = c.n;
  gemm(g);
  EXPECT_EQ(out.back(), 7.0f) << "the product wrote past C";
  out.pop_back();
  return out;
}

std::vector<GemmCase> gemm_cases() {
  std::vector<GemmCase> cases;
  const cpu::Epilogue epilogues[] = {cpu::Epilogue::kStore, cpu::Epilogue::kBias,
                                     cpu::Epilogue::kBiasRelu, cpu::Epilogue::kReluMask};
  const int shapes[][3] = {{1, 1, 1},     {5, 3, 7},       {6, 16, 8},    {7, 17, 9},
                           {13, 4, 128},  {128, 128, 128}, {129, 23, 31}, {4, 128, 128},
                           {128, 8, 128}, {2, 130, 3}};
  int e = 0;
  for (const auto& s : shapes) {
    for (bool t : {false, true}) cases.push_back({s[0], s[1], s[2], t, epilogues[e++ % 4]});
  }
  return cases;
}

std::vector<cpu::GemmFunction> gemms() {
  std::vector<cpu::GemmFunction> f = {&cpu::gemm_portable};
  if (cpu::cpu_has_avx2_fma()) f.push_back(&cpu::gemm_avx2);
  return f;
}

TEST(CpuGemm, MatchesFloat64ForEveryEpilogueLayoutAndRemainder) {
  std::uint64_t seed = 1000;
  for (const GemmCase& c : gemm_cases()) {
    const auto a = random_vector<float>(static_cast<std::size_t>(c.m) * c.k, ++seed);
    const auto b = random_vector<float>(static_cast<std::size_t>(c.k) * c.n, ++seed);
    const auto bias = random_vector<float>(c.n, ++seed);
    const auto mask = random_vector<float>(static_cast<std::size_t>(c.m) * c.n, ++seed);
    const auto expected = gemm_expected(c, a, b, bias, mask);
    for (cpu::GemmFunction gemm : gemms()) {
      const auto got = run_gemm(gemm, c, a, b, bias, mask);
      for (std::size_t i = 0; i < got.size(); ++i) {
        ASSERT_NEAR(got[i], expected[i], 1e-6 * c.k * (1 + std::abs(expected[i])))
            << c.m << "x" << c.n << "x" << c.k << " element " << i;
      }
      if (c.n % cpu::kPanelWidth == 0) {
        EXPECT_EQ(run_gemm(gemm, c, a, b, bias, mask, /*in_place=*/true), got)
            << c.m << "x" << c.n << "x" << c.k << ": B in place differs from B packed";
      }
    }
  }
}

// Each element of the AVX2 product is one fused multiply-add chain over k in order, so it equals
// std::fma applied in that order: the same bits whatever the blocking.
TEST(CpuGemm, Avx2ElementsAreOneFusedChainOverK) {
  if (!cpu::cpu_has_avx2_fma()) GTEST_SKIP() << "this CPU has no AVX2 + FMA";
  const GemmCase c{29, 37, 53, true, cpu::Epilogue::kStore};
  const auto a = random_vector<float>(static_cast<std::size_t>(c.m) * c.k, 5);
  const auto b = random_vector<float>(static_cast<std::size_t>(c.k) * c.n, 6);
  const auto got = run_gemm(&cpu::gemm_avx2, c, a, b, {}, {});
  for (int i = 0; i < c.m; ++i) {
    for (int j = 0; j < c.n; ++j) {
      float s = 0;
      for (int k = 0; k < c.k; ++k) s = std::fma(a[k * c.m + i], b[k * c.n + j], s);
      ASSERT_EQ(got[i * c.n + j], s) << i << "," << j;
    }
  }
}

TEST(CpuGemm, PackedPanelsHoldTheColumnsAndZeroPadding) {
  const int k = 3, n = 11;
  const auto b = random_vector<float>(k * n, 9);
  std::vector<float> plain(cpu::packed_panel_floats(k, n), -1.0f), trans(plain.size(), -1.0f);
  ASSERT_EQ(plain.size(), 2u * k * cpu::kPanelWidth);
  cpu::pack_panels(b.data(), n, false, k, n, plain.data());
  std::vector<float> bt(n * k);
  for (int kk = 0; kk < k; ++kk) {
    for (int j = 0; j < n; ++j) bt[j * k + kk] = b[kk * n + j];
  }
  cpu::pack_panels(bt.data(), k, true, k, n, trans.data());
  for (int p = 0; p < 2; ++p) {
    for (int kk = 0; kk < k; ++kk) {
      for (int c = 0; c < cpu::kPanelWidth; ++c) {
        const int j = p * cpu::kPanelWidth + c;
        const float want = j < n ? b[kk * n + j] : 0.0f;
        EXPECT_EQ(plain[(p * k + kk) * cpu::kPanelWidth + c], want);
        EXPECT_EQ(trans[(p * k + kk) * cpu::kPanelWidth + c], want);
      }
    }
  }
}

struct MlpCase {
  MlpSpec spec;
  int rows;
};

// The float32 MLP (the backend's chunks, one thread) against the float64 Eigen MLP, forward and
// backward with an input gradient, on shapes that cross the chunk and panel boundaries.
TEST(CpuMlpKernels, Float32MlpMatchesTheFloat64Reference) {
  const MlpCase cases[] = {{{8, {128, 128}, 4}, 1024},
                           {{4, {128, 128}, 2}, 129},
                           {{5, {12, 9}, 3}, 13},
                           {{3, {}, 2}, 200},
                           {{6, {17, 33, 9}, 5}, 127},
                           {{7, {40}, 1}, 257},
                           // Layer norm, at the paper's shape and across chunk boundaries.
                           {{8, {128, 128}, 4, true}, 1024},
                           {{6, {17, 33, 9}, 5, true}, 131}};
  std::uint64_t seed = 300;
  for (const MlpCase& c : cases) {
    const MlpLayout layout(c.spec);
    const int in = c.spec.input_dim, out = c.spec.output_dim;
    const auto p = random_vector<double>(layout.stride(), ++seed, -0.5, 0.5);
    const auto x = random_vector<double>(static_cast<std::size_t>(c.rows) * in, ++seed);
    const auto g = random_vector<double>(static_cast<std::size_t>(c.rows) * out, ++seed);
    const std::size_t hidden = std::max<std::size_t>(1, c.rows * layout.hidden_total());
    std::vector<double> h(hidden), y(c.rows * out), gp(layout.stride()), gx(c.rows * in);
    cpu::mlp_forward_reference<double>(layout, c.rows, p.data(), x.data(), h.data(), y.data());
    cpu::mlp_backward_reference<double>(layout, c.rows, p.data(), x.data(), h.data(), g.data(),
                                        gp.data(), gx.data());
    std::vector<float> pf(p.begin(), p.end()), xf(x.begin(), x.end()), gf(g.begin(), g.end());
    std::vector<float> hf(hidden), yf(y.size()), gpf(gp.size(), 5.0f), gxf(gx.size());
    cpu::forward_rows(layout, c.rows, pf.data(), xf.data(), hf.data(), yf.data());
    cpu::backward_rows(layout, c.rows, pf.data(), xf.data(), hf.data(), gf.data(), gpf.data(),
                       gxf.data());
    const std::string name = c.spec.describe() + " rows " + std::to_string(c.rows);
    for (std::size_t i = 0; i < y.size(); ++i) {
      ASSERT_NEAR(yf[i], y[i], 1e-4 * (1 + std::abs(y[i]))) << name << " output " << i;
    }
    for (std::size_t i = 0; i < gp.size(); ++i) {
      ASSERT_NEAR(gpf[i], gp[i], 1e-4 * (1 + std::abs(gp[i]))) << name << " parameter " << i;
    }
    for (std::size_t i = 0; i < gx.size(); ++i) {
      ASSERT_NEAR(gxf[i], gx[i], 1e-4 * (1 + std::abs(gx[i]))) << name << " input " << i;
    }
    // Padding floats get zero gradient.
    for (std::size_t i = 0; i < layout.stride(); ++i) {
      if (p[i] == 0 && gp[i] == 0) {
        EXPECT_EQ(gpf[i], 0.0f) << name << " padding " << i;
      }
    }
  }
}

struct Network {
  Network(Backend& b, const MlpLayout& layout, int replicas, int rows)
      : params(b.allocate_array<float>(replicas * layout.stride())),
        input(b.allocate_array<float>(static_cast<std::size_t>(replicas) * rows *
                                      layout.spec().input_dim)),
        hidden(b.allocate_array<float>(static_cast<std::size_t>(replicas) * rows *
                                       layout.hidden_total())),
        output(b.allocate_array<float>(static_cast<std::size_t>(replicas) * rows *
                                       layout.spec().output_dim)),
        grad_output(b.allocate_array<float>(output.size())),
        grad_params(b.allocate_array<float>(params.size())),
        grad_input(b.allocate_array<float>(input.size())) {}
  DeviceArray<float> params, input, hidden, output, grad_output, grad_params, grad_input;
};

void fill(Backend& b, DeviceArray<float>& a, std::uint64_t seed) {
  const auto v = random_vector<float>(a.size(), seed);
  b.copy_to_device(a.data(), v.data(), v.size() * sizeof(float));
}

std::vector<float> host(Backend& b, const DeviceArray<float>& a) {
  std::vector<float> v(a.size());
  b.copy_to_host(v.data(), a.data(), v.size() * sizeof(float));
  return v;
}

void expect_thread_count_free(const MlpLayout& layout);
void expect_fused_ascent_equals_composition(const MlpLayout& layout);

// Chunks are fixed by the row count and reduced in order: 1, 2 and 3 threads give the same bits,
// with and without layer norm.
TEST(CpuMlpKernels, BackendResultsDoNotDependOnTheThreadCount) {
  for (const bool layer_norm : {false, true}) {
    SCOPED_TRACE(layer_norm ? "layer norm" : "plain");
    expect_thread_count_free(MlpLayout(MlpSpec{8, {128, 128}, 4, layer_norm}));
  }
}

void expect_thread_count_free(const MlpLayout& layout) {
  constexpr int kReplicas = 3, kRows = 700;
  std::vector<std::vector<float>> outputs, grads, inputs;
  for (int threads : {1, 2, 3}) {
    auto backend = make_cpu_backend(threads);
    Network n(*backend, layout, kReplicas, kRows);
    fill(*backend, n.params, 1);
    fill(*backend, n.input, 2);
    fill(*backend, n.grad_output, 3);
    backend->mlp_forward(layout, kReplicas, kRows, n.params.data(), n.input.data(),
                         static_cast<std::size_t>(kRows) * 8, n.hidden.data(), n.output.data());
    backend->mlp_backward(layout, kReplicas, kRows, n.params.data(), n.input.data(),
                          static_cast<std::size_t>(kRows) * 8, n.hidden.data(),
                          n.grad_output.data(), n.grad_params.data(), n.grad_input.data());
    outputs.push_back(host(*backend, n.output));
    grads.push_back(host(*backend, n.grad_params));
    inputs.push_back(host(*backend, n.grad_input));
  }
  for (int t = 1; t < 3; ++t) {
    EXPECT_EQ(outputs[t], outputs[0]) << "threads " << t + 1;
    EXPECT_EQ(grads[t], grads[0]) << "threads " << t + 1;
    EXPECT_EQ(inputs[t], inputs[0]) << "threads " << t + 1;
  }
}

// The fused ξ step (forward, loss and backward per chunk) gives the bits of the default
// composition: forward, soft_bellman_ascent, backward; with and without layer norm.
TEST(CpuMlpKernels, FusedAscentGradientEqualsTheComposition) {
  for (const bool layer_norm : {false, true}) {
    SCOPED_TRACE(layer_norm ? "layer norm" : "plain");
    expect_fused_ascent_equals_composition(MlpLayout(MlpSpec{8, {128, 128}, 4, layer_norm}));
  }
}

void expect_fused_ascent_equals_composition(const MlpLayout& layout) {
  constexpr int kReplicas = 2, kRows = 333, kActions = 4;
  auto backend = make_cpu_backend(2);
  std::vector<float> xi[2], grads[2], grad_xi[2], metrics[2];
  for (int variant = 0; variant < 2; ++variant) {
    Network n(*backend, layout, kReplicas, kRows);
    fill(*backend, n.params, 11);
    fill(*backend, n.input, 12);
    auto q_next = backend->allocate_array<float>(kReplicas * kRows * kActions);
    fill(*backend, q_next, 13);
    auto lambda = backend->allocate_array<float>(kReplicas);
    auto mask = backend->allocate_array<float>(kReplicas * kRows);
    auto action = backend->allocate_array<std::int32_t>(kReplicas * kRows);
    auto metric = backend->allocate_array<float>(kReplicas * kNumMetrics);
    const float lambdas[kReplicas] = {0.1f, 1.0f};
    backend->copy_to_device(lambda.data(), lambdas, sizeof(lambdas));
    std::vector<float> m(kReplicas * kRows);
    std::vector<std::int32_t> a(kReplicas * kRows);
    for (int i = 0; i < kReplicas * kRows; ++i) {
      m[i] = i % 7 == 0 ? 0.0f : 1.0f;
      a[i] = (i * 5) % kActions;
    }
    backend->copy_to_device(mask.data(), m.data(), m.size() * sizeof(float));
    backend->copy_to_device(action.data(), a.data(), a.size() * sizeof(std::int32_t));
    AscentArgs args;
    args.replicas = kReplicas;
    args.batch = kRows;
    args.actions = kActions;
    args.lambda = lambda.data();
    args.q_next = q_next.data();
    args.xi = n.output.data();
    args.action = action.data();
    args.mask = mask.data();
    args.grad_xi = n.grad_output.data();
    args.metrics = metric.data();
    const std::size_t in_stride = static_cast<std::size_t>(kRows) * 8;
    if (variant == 0) {
      backend->ascent_gradient(layout, n.params.data(), n.input.data(), in_stride, n.hidden.data(),
                               n.output.data(), args, n.grad_params.data());
    } else {
      backend->Backend::ascent_gradient(layout, n.params.data(), n.input.data(), in_stride,
                                        n.hidden.data(), n.output.data(), args,
                                        n.grad_params.data());
    }
    xi[variant] = host(*backend, n.output);
    grads[variant] = host(*backend, n.grad_params);
    grad_xi[variant] = host(*backend, n.grad_output);
    metrics[variant] = host(*backend, metric);
  }
  EXPECT_EQ(xi[0], xi[1]);
  EXPECT_EQ(grad_xi[0], grad_xi[1]);
  EXPECT_EQ(grads[0], grads[1]);
  EXPECT_EQ(metrics[0], metrics[1]);
  EXPECT_GT(metrics[0][kAscentLossSum], 0.0f);
}

// The vector Adam runs adam_update's operations in its order: the same bits, with and without
// clipping and weight decay, including the scalar tail.
TEST(CpuMlpKernels, VectorAdamGivesTheScalarBits) {
  constexpr std::size_t kCount = 8 * 37 + 5;
  for (int variant = 0; variant < 3; ++variant) {
    auto p = random_vector<float>(kCount, 40 + variant), m = random_vector<float>(kCount, 50),
         v = random_vector<float>(kCount, 60, 0.0f, 1.0f);
    const auto g = random_vector<float>(kCount, 70, -3.0f, 3.0f);
    auto p2 = p, m2 = m, v2 = v;
    cpu::AdamRange r;
    r.params = p.data();
    r.m = m.data();
    r.v = v.data();
    r.grads = g.data();
    r.count = kCount;
    r.lr = 3e-3f;
    r.beta1 = 0.9f;
    r.beta2 = 0.999f;
    r.eps = 1e-8f;
    r.bias1 = adam_bias_correction(0.9f, 7);
    r.bias2 = adam_bias_correction(0.999f, 7);
    r.grad_clip = variant == 1 ? 1.0f : 0.0f;
    r.weight_decay = variant == 2 ? 0.1f : 0.0f;
    cpu::best_adam()(r);
    for (std::size_t i = 0; i < kCount; ++i) {
      adam_update<float>(p2[i], m2[i], v2[i], g[i], r.lr, r.beta1, r.beta2, r.eps, r.bias1, r.bias2,
                         r.grad_clip, r.weight_decay);
    }
    EXPECT_EQ(p, p2) << "variant " << variant;
    EXPECT_EQ(m, m2) << "variant " << variant;
    EXPECT_EQ(v, v2) << "variant " << variant;
  }
}

TEST(CpuThreadPool, RunsEveryTaskOnceOnAValidThread) {
  for (int threads : {1, 2, 4}) {
    cpu::ThreadPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (int count : {0, 1, 2, 3, 17, 100, 1000}) {
      std::vector<std::atomic<int>> seen(static_cast<std::size_t>(count));
      std::atomic<int> bad_thread{0};
      for (int repeat = 0; repeat < 20; ++repeat) {
        pool.run(count, [&](int task, int thread) {
          seen[task].fetch_add(1);
          if (thread < 0 || thread >= threads) bad_thread.fetch_add(1);
          if (task % 13 == 0) std::this_thread::sleep_for(std::chrono::microseconds(50));
        });
      }
      for (int i = 0; i < count; ++i) ASSERT_EQ(seen[i].load(), 20) << "task " << i;
      EXPECT_EQ(bad_thread.load(), 0);
    }
  }
}

}  // namespace
}  // namespace gladius
