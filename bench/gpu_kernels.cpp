// Per-kernel device times of the CUDA backend for the LunarLander config (obs 8, 4 actions,
// hidden 128-128, batch 1024) at R = 1, 5, 27, 135 replicas, and whole iterations of
// Off-GLADIUS, CQL and OptiDICE in the paper configs of the three environments. Each op is
// replayed from a CUDA graph (Backend::repeat, as in training) and timed with CUDA events on
// the backend's stream; the time column is per op (per iteration for the *Iteration cases).
#include <benchmark/benchmark.h>
#include <cuda_runtime_api.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/cql_trainer.hpp"
#include "gladius/dataset.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/off_gladius_trainer.hpp"
#include "gladius/optidice_trainer.hpp"
#include "host/cuda/cuda_backend.hpp"

namespace gladius {
namespace {

constexpr int kObs = 8, kActions = 4, kBatch = 1024;
constexpr std::int64_t kDatasetSize = 1 << 20;
constexpr int kOpsPerSample = 20;

std::vector<float> random_floats(std::size_t n, std::mt19937_64& rng) {
  std::uniform_real_distribution<float> dist(-1.0f, 1.0f);
  std::vector<float> v(n);
  for (auto& x : v) x = dist(rng);
  return v;
}

// The device state one LunarLander-shaped training step touches, for R replicas.
struct Fixture {
  explicit Fixture(int replicas)
      : backend(std::make_unique<CudaBackend>(0)),
        layout(MlpSpec{kObs, {128, 128}, kActions}),
        R(replicas) {
    std::mt19937_64 rng(1234);
    const std::size_t rb = std::size_t(R) * kBatch, stride = layout.stride();
    auto up = [&](const std::vector<float>& host) {
      DeviceArray<float> a = backend->allocate_array<float>(host.size());
      backend->copy_to_device(a.data(), host.data(), host.size() * sizeof(float));
      return a;
    };
    std::vector<float> p(R * stride);
    for (int r = 0; r < R; ++r) orthogonal_init(layout, 7 + r, 1.41421356f, p.data() + r * stride);
    params = up(p);
    grads = up(random_floats(R * stride, rng));
    m = backend->allocate_array<float>(R * stride);
    v = backend->allocate_array<float>(R * stride);
    obs_pair = up(random_floats(rb * 2 * kObs, rng));
    hidden = backend->allocate_array<float>(rb * 2 * layout.hidden_total());
    q = up(random_floats(rb * 2 * kActions, rng));
    xi = up(random_floats(rb * kActions, rng));
    grad_q = up(random_floats(rb * 2 * kActions, rng));
    reward = up(random_floats(rb, rng));
    mask = up(std::vector<float>(rb, 1.0f));
    std::vector<std::int32_t> a(rb);
    for (auto& x : a) x = std::int32_t(rng() % kActions);
    action = backend->allocate_array<std::int32_t>(rb);
    backend->copy_to_device(action.data(), a.data(), a.size() * sizeof(std::int32_t));
    lambda = up(std::vector<float>(R, 0.1f));
    metrics = backend->allocate_array<float>(std::size_t(R) * kNumMetrics);
    step_size = backend->allocate_array<StepSize>(R);
    std::vector<StepSize> sizes(R);
    backend->copy_to_device(step_size.data(), sizes.data(), sizes.size() * sizeof(StepSize));
    counters = backend->allocate_array<std::int64_t>(2);
    std::vector<std::uint64_t> s(R);
    for (int r = 0; r < R; ++r) s[r] = 1000 + r;
    seeds = backend->allocate_array<std::uint64_t>(R);
    backend->copy_to_device(seeds.data(), s.data(), s.size() * sizeof(std::uint64_t));
    data_obs = up(random_floats(kDatasetSize * kObs, rng));
    data_next = up(random_floats(kDatasetSize * kObs, rng));
    data_reward = up(random_floats(kDatasetSize, rng));
    data_mask = up(std::vector<float>(kDatasetSize, 1.0f));
    data_action = backend->allocate_array<std::int32_t>(kDatasetSize);
    view = DatasetView{kDatasetSize,       kObs,
                       data_obs.data(),    data_next.data(),
                       data_action.data(), data_reward.data(),
                       data_mask.data()};
    backend->synchronize();
  }

  std::unique_ptr<CudaBackend> backend;
  MlpLayout layout;
  int R;
  DeviceArray<float> params, grads, m, v, obs_pair, hidden, q, xi, grad_q, reward, mask, lambda,
      metrics;
  DeviceArray<std::int32_t> action;
  DeviceArray<StepSize> step_size;
  DeviceArray<std::int64_t> counters;
  DeviceArray<std::uint64_t> seeds;
  DeviceArray<float> data_obs, data_next, data_reward, data_mask;
  DeviceArray<std::int32_t> data_action;
  DatasetView view;
};

// Times `op` replayed kOpsPerSample times per sample from a CUDA graph.
void time_op(benchmark::State& state, Fixture& f, const std::string& key,
             const std::function<void()>& op) {
  cudaEvent_t start, stop;
  cudaEventCreate(&start);
  cudaEventCreate(&stop);
  f.backend->repeat(key, op, 3);  // eager run, capture, warm replays
  f.backend->synchronize();
  for (auto _ : state) {
    cudaEventRecord(start, f.backend->stream());
    f.backend->repeat(key, op, kOpsPerSample);
    cudaEventRecord(stop, f.backend->stream());
    cudaEventSynchronize(stop);
    float ms = 0;
    cudaEventElapsedTime(&ms, start, stop);
    state.SetIterationTime(ms * 1e-3 / kOpsPerSample);
  }
  state.counters["replicas"] = f.R;
  cudaEventDestroy(start);
  cudaEventDestroy(stop);
}

bool have_device(benchmark::State& state) {
  if (cuda_available()) return true;
  state.SkipWithError("no CUDA device");
  return false;
}

void BM_MlpForward2B(benchmark::State& state) {
  if (!have_device(state)) return;
  Fixture f(int(state.range(0)));
  time_op(state, f, "forward", [&] {
    f.backend->mlp_forward(f.layout, f.R, 2 * kBatch, f.params.data(), f.obs_pair.data(),
                           2 * kBatch * kObs, f.hidden.data(), f.q.data());
  });
  const double flops = 2.0 * double(f.layout.num_parameters()) * 2 * kBatch * f.R;
  state.counters["FLOP/s"] =
      benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_MlpBackward2B(benchmark::State& state) {
  if (!have_device(state)) return;
  Fixture f(int(state.range(0)));
  f.backend->mlp_forward(f.layout, f.R, 2 * kBatch, f.params.data(), f.obs_pair.data(),
                         2 * kBatch * kObs, f.hidden.data(), f.q.data());
  time_op(state, f, "backward", [&] {
    f.backend->mlp_backward(f.layout, f.R, 2 * kBatch, f.params.data(), f.obs_pair.data(),
                            2 * kBatch * kObs, f.hidden.data(), f.grad_q.data(), f.grads.data(),
                            nullptr);
  });
  const double flops = 4.0 * double(f.layout.num_parameters()) * 2 * kBatch * f.R;
  state.counters["FLOP/s"] =
      benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_SoftBellmanDescent(benchmark::State& state) {
  if (!have_device(state)) return;
  Fixture f(int(state.range(0)));
  DescentArgs a;
  a.replicas = f.R;
  a.batch = kBatch;
  a.actions = kActions;
  a.lambda = f.lambda.data();
  a.q = f.q.data();
  a.xi = f.xi.data();
  a.action = f.action.data();
  a.reward = f.reward.data();
  a.mask = f.mask.data();
  a.grad_q = f.grad_q.data();
  a.metrics = f.metrics.data();
  time_op(state, f, "descent", [&] { f.backend->soft_bellman_descent(a); });
}

// The ascent loss's arguments over the fixture's buffers.
AscentArgs ascent_args(Fixture& f) {
  AscentArgs a;
  a.replicas = f.R;
  a.batch = kBatch;
  a.actions = kActions;
  a.lambda = f.lambda.data();
  a.q_next = f.q.data();
  a.xi = f.xi.data();
  a.action = f.action.data();
  a.mask = f.mask.data();
  a.grad_xi = f.grad_q.data();
  a.metrics = f.metrics.data();
  return a;
}

void BM_SoftBellmanAscent(benchmark::State& state) {
  if (!have_device(state)) return;
  Fixture f(int(state.range(0)));
  const AscentArgs a = ascent_args(f);
  time_op(state, f, "ascent", [&] { f.backend->soft_bellman_ascent(a); });
}

// One xi step's gradient on B rows (forward, ascent loss, backward): the CUDA backend's fused
// ascent_gradient (state.range(1) = 1) against its three unfused operations (0), which it
// replaced in the trainer.
void BM_AscentGradient(benchmark::State& state) {
  if (!have_device(state)) return;
  Fixture f(int(state.range(0)));
  const bool fused = state.range(1) != 0;
  const AscentArgs a = ascent_args(f);
  time_op(state, f, fused ? "ascent_gradient" : "ascent_gradient_unfused", [&] {
    if (fused) {
      f.backend->ascent_gradient(f.layout, f.params.data(), f.obs_pair.data(), 2 * kBatch * kObs,
                                 f.hidden.data(), f.xi.data(), a, f.grads.data());
    } else {
      f.backend->Backend::ascent_gradient(f.layout, f.params.data(), f.obs_pair.data(),
                                          2 * kBatch * kObs, f.hidden.data(), f.xi.data(), a,
                                          f.grads.data());
    }
  });
  const double flops = 6.0 * double(f.layout.num_parameters()) * kBatch * f.R;
  state.counters["FLOP/s"] =
      benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_AdamStep(benchmark::State& state) {
  if (!have_device(state)) return;
  Fixture f(int(state.range(0)));
  AdamArgs a;
  a.replicas = f.R;
  a.stride = f.layout.stride();
  a.params = f.params.data();
  a.grads = f.grads.data();
  a.m = f.m.data();
  a.v = f.v.data();
  a.step_size = f.step_size.data();
  a.step = f.counters.data();
  a.schedule_clock = f.counters.data() + 1;  // the kernel reads it: never null
  time_op(state, f, "adam", [&] { f.backend->adam_step(a); });
  state.counters["GB/s"] = benchmark::Counter(28.0 * double(a.stride) * f.R,
                                              benchmark::Counter::kIsIterationInvariantRate);
}

void BM_SampleTransitions(benchmark::State& state) {
  if (!have_device(state)) return;
  Fixture f(int(state.range(0)));
  SampleArgs a{f.R,
               kBatch,
               f.seeds.data(),
               f.counters.data() + 1,
               0,
               f.obs_pair.data(),
               f.action.data(),
               f.reward.data(),
               f.mask.data()};
  time_op(state, f, "sample", [&] {
    f.backend->sample_transitions(f.view, a);
    f.backend->increment(f.counters.data() + 1);
  });
}

// The paper's configs (docs/DESIGN.md section 1): environment, observation size, actions.
struct PaperConfig {
  const char* env;
  int obs_dim;
  int actions;
};
constexpr PaperConfig kPaperConfigs[] = {
    {"CartPole-v1", 4, 2}, {"Acrobot-v1", 6, 3}, {"LunarLander-v3", 8, 4}};

// A random dataset of the paper config's shapes (the timing does not depend on the values).
Dataset random_dataset(const PaperConfig& paper) {
  std::mt19937_64 rng(99);
  Dataset data;
  data.obs_dim = paper.obs_dim;
  data.num_actions = paper.actions;
  const int n = 100000;
  data.obs = random_floats(std::size_t(n) * paper.obs_dim, rng);
  data.next_obs = random_floats(std::size_t(n) * paper.obs_dim, rng);
  data.reward = random_floats(n, rng);
  for (int i = 0; i < n; ++i) {
    data.action.push_back(std::int32_t(rng() % paper.actions));
    data.terminated.push_back(rng() % 50 == 0);
    data.truncated.push_back(0);
  }
  return data;
}

// R replicas (seeds 0 .. R-1) of the config's first replica.
void set_replicas(TrainerConfig& config, int R) {
  const ReplicaConfig base = config.replicas.front();
  config.replicas.clear();
  for (int r = 0; r < R; ++r)
    config.replicas.push_back(ReplicaConfig{std::uint64_t(r), base.lr_q, base.lr_xi, base.lambda});
}

// Whole iterations through a trainer (for Off-GLADIUS: xi_steps ascent steps and one descent
// step), with the paper config of the environment and R replicas, timed over a CUDA-graph
// replay.
void time_iterations(benchmark::State& state, const PaperConfig& paper, int R, CudaBackend& backend,
                     Trainer& trainer) {
  trainer.train(5);
  backend.synchronize();
  constexpr int kIterations = 20;
  cudaStream_t stream = backend.stream();
  cudaEvent_t start, stop;
  cudaEventCreate(&start);
  cudaEventCreate(&stop);
  for (auto _ : state) {
    cudaEventRecord(start, stream);
    trainer.train(kIterations);
    cudaEventRecord(stop, stream);
    cudaEventSynchronize(stop);
    float ms = 0;
    cudaEventElapsedTime(&ms, start, stop);
    state.SetIterationTime(ms * 1e-3 / kIterations);
  }
  state.SetLabel(paper.env);
  state.counters["replicas"] = R;
  state.counters["it/s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["replica_it/s"] =
      benchmark::Counter(double(R), benchmark::Counter::kIsIterationInvariantRate);
  cudaEventDestroy(start);
  cudaEventDestroy(stop);
}

void BM_OffGladiusIteration(benchmark::State& state) {
  if (!have_device(state)) return;
  const PaperConfig& paper = kPaperConfigs[state.range(0)];
  const int R = int(state.range(1));
  auto backend = std::make_unique<CudaBackend>(0);
  OffGladiusConfig config = OffGladiusConfig::paper_defaults(paper.env);
  set_replicas(config, R);
  OffGladiusTrainer trainer(*backend, random_dataset(paper), config);
  time_iterations(state, paper, R, *backend, trainer);
}

// One CQL iteration: one Q update (TD + conservative term) and the target bookkeeping.
void BM_CqlIteration(benchmark::State& state) {
  if (!have_device(state)) return;
  const PaperConfig& paper = kPaperConfigs[state.range(0)];
  const int R = int(state.range(1));
  auto backend = std::make_unique<CudaBackend>(0);
  CqlConfig config = CqlConfig::paper_defaults(paper.env);
  set_replicas(config.common, R);
  CqlTrainer trainer(*backend, random_dataset(paper), config);
  time_iterations(state, paper, R, *backend, trainer);
}

// One OptiDICE iteration: the nu, w and policy updates.
void BM_OptiDiceIteration(benchmark::State& state) {
  if (!have_device(state)) return;
  const PaperConfig& paper = kPaperConfigs[state.range(0)];
  const int R = int(state.range(1));
  auto backend = std::make_unique<CudaBackend>(0);
  OptiDiceConfig config = OptiDiceConfig::paper_defaults(paper.env);
  set_replicas(config.common, R);
  OptiDiceTrainer trainer(*backend, random_dataset(paper), config);
  time_iterations(state, paper, R, *backend, trainer);
}

// MinTime counts manual (GPU) time: a short budget keeps each case to about a second of wall.
#define GLADIUS_REPLICA_BENCH(fn)                                                         \
  BENCHMARK(fn)->Arg(1)->Arg(5)->Arg(27)->Arg(135)->UseManualTime()->MinTime(0.02)->Unit( \
      benchmark::kMicrosecond)

GLADIUS_REPLICA_BENCH(BM_MlpForward2B);
GLADIUS_REPLICA_BENCH(BM_MlpBackward2B);
GLADIUS_REPLICA_BENCH(BM_SoftBellmanDescent);
GLADIUS_REPLICA_BENCH(BM_SoftBellmanAscent);
GLADIUS_REPLICA_BENCH(BM_AdamStep);
BENCHMARK(BM_AscentGradient)
    ->ArgsProduct({{1, 5, 27, 135}, {0, 1}})
    ->UseManualTime()
    ->MinTime(0.02)
    ->Unit(benchmark::kMicrosecond);
GLADIUS_REPLICA_BENCH(BM_SampleTransitions);
BENCHMARK(BM_OffGladiusIteration)
    ->ArgsProduct({{0, 1, 2}, {1, 5, 27, 135}})
    ->UseManualTime()
    ->MinTime(0.05)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CqlIteration)
    ->ArgsProduct({{0, 1, 2}, {1, 5}})
    ->UseManualTime()
    ->MinTime(0.05)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OptiDiceIteration)
    ->ArgsProduct({{0, 1, 2}, {1, 5}})
    ->UseManualTime()
    ->MinTime(0.05)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace gladius
