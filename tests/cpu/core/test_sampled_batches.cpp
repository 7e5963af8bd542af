// SampledBatches (host/core/trainer_support.hpp): its accessors find each stream's s rows, s'
// rows, actions, rewards and masks where Backend::sample_transitions writes them (SampleArgs
// layout), for one stream and for several.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/dataset.hpp"
#include "host/core/trainer_support.hpp"

namespace gladius {
namespace {

// Row i: obs (i, i + 0.25), next_obs (i + 0.5, i + 0.75), reward i, action i % 3, every 5th
// row terminated. Each field names the row it came from.
Dataset labelled_dataset(int n) {
  Dataset d;
  d.obs_dim = 2;
  d.num_actions = 3;
  for (int i = 0; i < n; ++i) {
    const float f = static_cast<float>(i);
    d.obs.insert(d.obs.end(), {f, f + 0.25f});
    d.next_obs.insert(d.next_obs.end(), {f + 0.5f, f + 0.75f});
    d.action.push_back(i % 3);
    d.reward.push_back(f);
    d.terminated.push_back(i % 5 == 0 ? 1 : 0);
    d.truncated.push_back(0);
  }
  return d;
}

void expect_streams_consistent(int streams) {
  SCOPED_TRACE("streams " + std::to_string(streams));
  auto cpu = make_cpu_backend();
  const Dataset data = labelled_dataset(97);
  const DeviceDataset device = upload_training_dataset(*cpu, data);
  const int R = 2, B = 5, d = data.obs_dim;
  const auto seeds = upload_sampler_seeds(*cpu, {ReplicaConfig{11}, ReplicaConfig{12}});
  const auto iteration = cpu->allocate_array<std::int64_t>(1);
  cpu->fill_zero(iteration.data(), sizeof(std::int64_t));
  SampledBatches batches(*cpu, R, B, d, streams);
  batches.sample(*cpu, device.view, seeds.data(), iteration.data(), 0);

  const std::vector<float> pairs = download(*cpu, batches.obs_pair.data(), batches.obs_pair.size());
  for (int j = 0; j < streams; ++j) {
    const std::size_t s_at = batches.obs(j) - batches.obs_pair.data();
    const std::size_t next_at = batches.next_obs(j) - batches.obs_pair.data();
    const std::vector<float> reward = download(*cpu, batches.rewards(j), std::size_t(R) * B);
    const std::vector<float> mask = download(*cpu, batches.masks(j), std::size_t(R) * B);
    const std::vector<std::int32_t> action = download(*cpu, batches.actions(j), std::size_t(R) * B);
    for (int r = 0; r < R; ++r) {
      for (int n = 0; n < B; ++n) {
        const std::size_t row = std::size_t(r) * batches.pair_stride + std::size_t(n) * d;
        const float i = pairs[s_at + row];
        const std::size_t meta = std::size_t(r) * B + n;
        ASSERT_EQ(pairs[s_at + row + 1], i + 0.25f) << "stream " << j << " replica " << r;
        EXPECT_EQ(pairs[next_at + row], i + 0.5f) << "stream " << j << " replica " << r;
        EXPECT_EQ(pairs[next_at + row + 1], i + 0.75f) << "stream " << j << " replica " << r;
        EXPECT_EQ(reward[meta], i) << "stream " << j << " replica " << r;
        EXPECT_EQ(action[meta], static_cast<int>(i) % 3);
        EXPECT_EQ(mask[meta], static_cast<int>(i) % 5 == 0 ? 0.0f : 1.0f);
      }
    }
  }
  // The s' rows of streams 0 .. S - 2 follow one another (one forward covers them).
  for (int j = 1; j + 1 < streams; ++j)
    EXPECT_EQ(batches.next_obs(j), batches.next_obs(0) + std::size_t(j) * B * d);
  // The last stream's [s; s'] is contiguous.
  EXPECT_EQ(batches.next_obs(streams - 1), batches.obs(streams - 1) + std::size_t(B) * d);
}

TEST(SampledBatches, AccessorsFindWhatTheSamplerWrote) {
  expect_streams_consistent(1);
  expect_streams_consistent(4);
}

}  // namespace
}  // namespace gladius
