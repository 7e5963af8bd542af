// What every scheduler (Off-GLADIUS, CQL, OptiDICE) needs around the Backend: seed streams, host
// <-> backend copies, the dataset resident on the backend, and the metrics read-back.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/dataset.hpp"
#include "gladius/off_gladius_config.hpp"
#include "gladius/trainer_config.hpp"
#include "gladius/training_metrics.hpp"

namespace gladius {

// Independent streams derived from a replica's seed (splitmix64 of splitmix64(seed) ^ stream).
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream);
inline constexpr std::uint64_t kSamplerStream = 0x73616d706c6572ull;
inline constexpr std::uint64_t kFirstNetworkInitStream = 0x715f696e6974ull;       // Q, or a policy
inline constexpr std::uint64_t kSecondNetworkInitStream = 0x78695f696e6974ull;    // xi, or w
inline constexpr std::uint64_t kBehaviorNetworkInitStream = 0x62635f696e6974ull;  // pi_b
inline constexpr std::uint64_t kThirdNetworkInitStream = 0x6e755f696e6974ull;     // nu

template <class T>
void upload(Backend& backend, DeviceArray<T>& dst, const std::vector<T>& src) {
  if (src.size() != dst.size()) throw std::logic_error("upload size mismatch");
  backend.copy_to_device(dst.data(), src.data(), src.size() * sizeof(T));
}

template <class T>
std::vector<T> download(Backend& backend, const T* src, std::size_t count) {
  std::vector<T> out(count);
  backend.copy_to_host(out.data(), src, count * sizeof(T));
  return out;
}

// A dataset resident on the backend (mask = 1 - terminated) and its view for the sampler.
struct DeviceDataset {
  DeviceArray<float> obs, next_obs, reward, mask;
  DeviceArray<std::int32_t> action;
  DatasetView view;
};

// Validates `data` for training (Dataset::validate, non-empty, fewer than 2^32 rows) and uploads
// every row.
DeviceDataset upload_training_dataset(Backend& backend, const Dataset& data);
// Uploads the rows `rows` of `data`, in that order.
DeviceDataset upload_dataset_rows(Backend& backend, const Dataset& data,
                                  const std::vector<std::size_t>& rows);

// Each replica's sampler key, derive_seed(seed, kSamplerStream), resident on the backend.
DeviceArray<std::uint64_t> upload_sampler_seeds(Backend& backend,
                                                const std::vector<ReplicaConfig>& replicas);

// The batches a trainer draws per iteration, in the SampleLayout (gladius/sample_layout.hpp):
// per replica 2 S B observation rows (S = streams), and S x R x B actions, rewards and masks.
struct SampledBatches {
  DeviceArray<float> obs_pair, reward, mask;
  DeviceArray<std::int32_t> action;
  int replicas = 0;
  int batch = 0;
  int streams = 1;
  std::size_t pair_stride = 0;  // obs_pair floats from one replica to the next
  SampleLayout layout;

  SampledBatches() = default;
  SampledBatches(Backend& backend, int replicas, int batch, int obs_dim, int streams = 1);

  // Draws Philox streams first_stream .. first_stream + streams - 1 from `data`.
  void sample(Backend& backend, const DatasetView& data, const std::uint64_t* seeds,
              const std::int64_t* iteration, std::uint32_t first_stream);
  // Stream j's s rows of replica 0 (its s' rows follow for the last stream).
  const float* obs(int j) const { return obs_pair.data() + layout.obs_row(j) * layout.obs_dim; }
  // Stream j's s' rows of replica 0. Those of streams 0 .. S - 2 follow one another from
  // next_obs(0) on.
  const float* next_obs(int j) const {
    return obs_pair.data() + layout.next_obs_row(j) * layout.obs_dim;
  }
  // Stream j's actions, rewards and masks of replica 0 (replica r follows at r B).
  const std::int32_t* actions(int j) const { return action.data() + meta_offset(j); }
  const float* rewards(int j) const { return reward.data() + meta_offset(j); }
  const float* masks(int j) const { return mask.data() + meta_offset(j); }

 private:
  std::size_t meta_offset(int j) const { return layout.meta_offset(j, 0, replicas); }
};

// A key for Backend::repeat() that no other trainer uses: a captured iteration bakes in its
// trainer's buffers, so two trainers must never share one.
std::string unique_graph_key(const std::string& algorithm);

// One replica's Adam step for a network whose base learning rate is `lr`: the run's schedule
// (constant, or inverse_time c1 = lr, c2 = schedule_c2), or the replica's lr_decay k as
// lr / (1 + k t) = (lr / k) / (1 / k - 1 + (t + 1)) on the inverse-time clock, with the
// replica's gradient clipping and weight decay.
StepSize replica_step_size(const OffGladiusConfig& config, const ReplicaConfig& replica, float lr);

// The dataset's mean reward / (1 - gamma): the value of earning its average reward forever, the
// level that init_bias_from_data starts Q and xi at. Residual-gradient descent moves a common
// shift of every Q(s, a) with (1 - gamma)^2 times the curvature of a single entry (1e-4 at
// gamma 0.99), so starting there saves it the slowest part of its way.
float mean_reward_level(const Dataset& data, float gamma);
// Sets the output layer's biases of one replica's parameters (layout's flat layout) to `bias`.
void set_output_bias(const MlpLayout& layout, float bias, float* params);

// Copies R x kNumMetrics accumulated metrics back, zeroes them, and returns their means.
TrainingMetrics read_and_reset_metrics(Backend& backend, float* metrics, int replicas,
                                       std::int64_t iteration);

}  // namespace gladius
