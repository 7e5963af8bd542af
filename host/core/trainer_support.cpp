#include "host/core/trainer_support.hpp"

#include <algorithm>
#include <atomic>
#include <numeric>

namespace gladius {
namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace

std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  return splitmix64(splitmix64(seed) ^ stream);
}

std::string unique_graph_key(const std::string& algorithm) {
  static std::atomic<std::uint64_t> next_id{0};
  return algorithm + "-iteration-" + std::to_string(next_id++);
}

DeviceDataset upload_training_dataset(Backend& backend, const Dataset& data) {
  data.validate("training dataset");
  if (data.size() == 0) throw std::invalid_argument("the training dataset has no transitions");
  if (data.size() > kMaxDatasetRows) {
    throw std::invalid_argument("the training dataset has more than 2^32 transitions");
  }
  std::vector<std::size_t> all(static_cast<std::size_t>(data.size()));
  std::iota(all.begin(), all.end(), std::size_t{0});
  return upload_dataset_rows(backend, data, all);
}

DeviceDataset upload_dataset_rows(Backend& backend, const Dataset& data,
                                  const std::vector<std::size_t>& rows) {
  const std::size_t d = static_cast<std::size_t>(data.obs_dim), n = rows.size();
  std::vector<float> obs(n * d), next_obs(n * d), reward(n), mask(n);
  std::vector<std::int32_t> action(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = rows[i];
    std::copy_n(data.obs.begin() + static_cast<std::ptrdiff_t>(j * d), d,
                obs.begin() + static_cast<std::ptrdiff_t>(i * d));
    std::copy_n(data.next_obs.begin() + static_cast<std::ptrdiff_t>(j * d), d,
                next_obs.begin() + static_cast<std::ptrdiff_t>(i * d));
    reward[i] = data.reward[j];
    mask[i] = data.terminated[j] != 0 ? 0.0f : 1.0f;  // a truncation still bootstraps
    action[i] = data.action[j];
  }
  DeviceDataset out;
  out.obs = backend.allocate_array<float>(n * d);
  out.next_obs = backend.allocate_array<float>(n * d);
  out.reward = backend.allocate_array<float>(n);
  out.mask = backend.allocate_array<float>(n);
  out.action = backend.allocate_array<std::int32_t>(n);
  upload(backend, out.obs, obs);
  upload(backend, out.next_obs, next_obs);
  upload(backend, out.reward, reward);
  upload(backend, out.mask, mask);
  upload(backend, out.action, action);
  out.view = DatasetView{static_cast<std::int64_t>(n),
                         data.obs_dim,
                         out.obs.data(),
                         out.next_obs.data(),
                         out.action.data(),
                         out.reward.data(),
                         out.mask.data()};
  return out;
}

DeviceArray<std::uint64_t> upload_sampler_seeds(Backend& backend,
                                                const std::vector<ReplicaConfig>& replicas) {
  std::vector<std::uint64_t> seeds;
  for (const ReplicaConfig& rc : replicas) seeds.push_back(derive_seed(rc.seed, kSamplerStream));
  DeviceArray<std::uint64_t> out = backend.allocate_array<std::uint64_t>(seeds.size());
  upload(backend, out, seeds);
  return out;
}

SampledBatches::SampledBatches(Backend& backend, int replicas_, int batch_, int obs_dim,
                               int streams_)
    : replicas(replicas_), batch(batch_), streams(streams_), layout{batch_, obs_dim, streams_} {
  pair_stride = layout.replica_floats();
  const std::size_t rows = std::size_t(streams_) * replicas_ * batch_;
  obs_pair = backend.allocate_array<float>(rows * 2 * obs_dim);
  reward = backend.allocate_array<float>(rows);
  mask = backend.allocate_array<float>(rows);
  action = backend.allocate_array<std::int32_t>(rows);
}

void SampledBatches::sample(Backend& backend, const DatasetView& data, const std::uint64_t* seeds,
                            const std::int64_t* iteration, std::uint32_t first_stream) {
  SampleArgs args{replicas,        batch,         seeds,         iteration,  first_stream,
                  obs_pair.data(), action.data(), reward.data(), mask.data()};
  args.streams = streams;
  backend.sample_transitions(data, args);
}

TrainingMetrics read_and_reset_metrics(Backend& backend, float* metrics, int replicas,
                                       std::int64_t iteration) {
  const std::size_t count = static_cast<std::size_t>(replicas) * kNumMetrics;
  const std::vector<float> raw = download(backend, metrics, count);
  backend.fill_zero(metrics, count * sizeof(float));
  TrainingMetrics m;
  m.iteration = iteration;
  for (int r = 0; r < replicas; ++r) {
    const float* x = raw.data() + static_cast<std::size_t>(r) * kNumMetrics;
    const double descents = std::max(1.0, static_cast<double>(x[kDescentSteps]));
    const double ascents = std::max(1.0, static_cast<double>(x[kAscentSteps]));
    m.descent_loss.push_back(x[kDescentLossSum] / descents);
    m.mean_q.push_back(x[kMeanQSum] / descents);
    m.ascent_loss.push_back(x[kAscentLossSum] / ascents);
    m.td_term.push_back(x[kTdTermSum] / descents);
    m.debias_term.push_back(x[kDebiasTermSum] / descents);
    m.negative_rows.push_back(x[kNegativeRowsSum] / descents);
    m.max_abs_q.push_back(x[kMaxAbsQ]);
  }
  return m;
}

float mean_reward_level(const Dataset& data, float gamma) {
  if (data.reward.empty()) return 0.0f;
  double sum = 0;
  for (float r : data.reward) sum += r;
  return static_cast<float>(sum / static_cast<double>(data.reward.size()) / (1.0 - gamma));
}

void set_output_bias(const MlpLayout& layout, float bias, float* params) {
  const LayerSlice& out = layout.layers().back();
  for (int o = 0; o < out.out; ++o) params[out.bias_offset + static_cast<std::size_t>(o)] = bias;
}

StepSize replica_step_size(const OffGladiusConfig& config, const ReplicaConfig& replica, float lr) {
  StepSize s;
  if (replica.lr_decay > 0) {
    const double k = replica.lr_decay;
    s.c1 = static_cast<float>(lr / k);
    s.c2 = static_cast<float>(1.0 / k - 1.0);
    s.inverse_time = 1;
  } else {
    s.c1 = lr;
    s.c2 = config.schedule_c2;
    s.inverse_time = config.schedule == StepSchedule::kInverseTime ? 1 : 0;
  }
  s.grad_clip = replica.grad_clip;
  s.weight_decay = replica.weight_decay;
  return s;
}

}  // namespace gladius
