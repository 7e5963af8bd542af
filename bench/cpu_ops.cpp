// CPU backend microbenchmarks: MLP forward/backward of the paper's shapes at batch 1024 and 2048
// (rows/s), and one full Off-GLADIUS iteration per paper config (it/s).
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/off_gladius_trainer.hpp"

namespace gladius {
namespace {

// The paper's environments: observation size, actions, xi_steps (docs/DESIGN.md section 1).
struct PaperShape {
  const char* env;
  int obs_dim;
  int actions;
  int xi_steps;
};
constexpr PaperShape kShapes[] = {
    {"CartPole-v1", 4, 2, 5}, {"Acrobot-v1", 6, 3, 5}, {"LunarLander-v3", 8, 4, 10}};

std::vector<float> random_floats(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> dist(0.0f, 1.0f);
  std::vector<float> v(n);
  for (auto& x : v) x = dist(rng);
  return v;
}

Dataset random_dataset(const PaperShape& shape, std::int64_t n) {
  Dataset d;
  d.obs_dim = shape.obs_dim;
  d.num_actions = shape.actions;
  d.obs = random_floats(static_cast<std::size_t>(n) * shape.obs_dim, 1);
  d.next_obs = random_floats(static_cast<std::size_t>(n) * shape.obs_dim, 2);
  d.reward = random_floats(static_cast<std::size_t>(n), 3);
  std::mt19937 rng(4);
  for (std::int64_t i = 0; i < n; ++i) {
    d.action.push_back(static_cast<std::int32_t>(rng() % shape.actions));
    d.terminated.push_back(rng() % 50 == 0);
    d.truncated.push_back(0);
  }
  return d;
}

struct MlpBuffers {
  MlpLayout layout;
  DeviceArray<float> params, input, hidden, output, grad_output, grad_params;
  MlpBuffers(Backend& b, const PaperShape& shape, int rows)
      : layout(MlpSpec{shape.obs_dim, {128, 128}, shape.actions}) {
    params = b.allocate_array<float>(layout.stride());
    orthogonal_init(layout, 1, 1.41421356f, params.data());
    input = b.allocate_array<float>(static_cast<std::size_t>(rows) * shape.obs_dim);
    const auto x = random_floats(input.size(), 5);
    b.copy_to_device(input.data(), x.data(), x.size() * sizeof(float));
    hidden = b.allocate_array<float>(rows * layout.hidden_total());
    output = b.allocate_array<float>(static_cast<std::size_t>(rows) * shape.actions);
    grad_output = b.allocate_array<float>(output.size());
    grad_params = b.allocate_array<float>(layout.stride());
  }
};

void BM_MlpForward(benchmark::State& state) {
  const PaperShape& shape = kShapes[state.range(0)];
  const int rows = static_cast<int>(state.range(1));
  auto backend = make_cpu_backend();
  MlpBuffers m(*backend, shape, rows);
  for (auto _ : state) {
    backend->mlp_forward(m.layout, 1, rows, m.params.data(), m.input.data(), 0, m.hidden.data(),
                         m.output.data());
    benchmark::DoNotOptimize(m.output.data());
  }
  state.SetLabel(std::string(shape.env) + " " + m.layout.spec().describe());
  state.counters["rows/s"] =
      benchmark::Counter(static_cast<double>(rows) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}

void BM_MlpBackward(benchmark::State& state) {
  const PaperShape& shape = kShapes[state.range(0)];
  const int rows = static_cast<int>(state.range(1));
  auto backend = make_cpu_backend();
  MlpBuffers m(*backend, shape, rows);
  backend->mlp_forward(m.layout, 1, rows, m.params.data(), m.input.data(), 0, m.hidden.data(),
                       m.output.data());
  for (auto _ : state) {
    backend->mlp_backward(m.layout, 1, rows, m.params.data(), m.input.data(), 0, m.hidden.data(),
                          m.output.data(), m.grad_params.data(), nullptr);
    benchmark::DoNotOptimize(m.grad_params.data());
  }
  state.SetLabel(std::string(shape.env) + " " + m.layout.spec().describe());
  state.counters["rows/s"] =
      benchmark::Counter(static_cast<double>(rows) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}

// One ascent-descent iteration of the paper config (batch 1024, hidden 128,128), R replicas.
void BM_OffGladiusIteration(benchmark::State& state) {
  const PaperShape& shape = kShapes[state.range(0)];
  const int replicas = static_cast<int>(state.range(1));
  auto backend = make_cpu_backend();
  const Dataset data = random_dataset(shape, 100000);
  OffGladiusConfig config = OffGladiusConfig::paper_defaults(shape.env);
  config.replicas.resize(static_cast<std::size_t>(replicas), config.replicas.front());
  for (int r = 0; r < replicas; ++r) config.replicas[r].seed = static_cast<std::uint64_t>(r);
  OffGladiusTrainer trainer(*backend, data, config);
  trainer.train(2);  // warm-up
  for (auto _ : state) trainer.train(1);
  trainer.read_metrics();
  state.SetLabel(std::string(shape.env) + " xi_steps " + std::to_string(shape.xi_steps) + " R " +
                 std::to_string(replicas));
  state.counters["it/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["replica_it/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * static_cast<double>(replicas),
                         benchmark::Counter::kIsRate);
}

// The LunarLander paper config (R = 1) on `threads` threads and 1M transitions, as
// bench/pytorch_reference.py --device cpu runs it; bench/cpu_vs_pytorch.py runs the two side by
// side.
void BM_LunarLanderIteration(benchmark::State& state) {
  const PaperShape& shape = kShapes[2];
  auto backend = make_cpu_backend(static_cast<int>(state.range(0)));
  const Dataset data = random_dataset(shape, 1000000);
  OffGladiusTrainer trainer(*backend, data, OffGladiusConfig::paper_defaults(shape.env));
  trainer.train(5);  // warm-up
  for (auto _ : state) trainer.train(1);
  trainer.read_metrics();
  state.SetLabel(backend->name());
  state.counters["it/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK(BM_MlpForward)->ArgsProduct({{0, 1, 2}, {1024, 2048}})->UseRealTime();
BENCHMARK(BM_MlpBackward)->ArgsProduct({{0, 1, 2}, {1024, 2048}})->UseRealTime();
BENCHMARK(BM_OffGladiusIteration)->ArgsProduct({{0, 1, 2}, {1, 5}})->UseRealTime()->MinTime(2.0);
// threads 0: the backend's default, every core this process may use.
BENCHMARK(BM_LunarLanderIteration)->ArgName("threads")->Arg(1)->Arg(0)->UseRealTime()->MinTime(3.0);

}  // namespace
}  // namespace gladius

BENCHMARK_MAIN();
