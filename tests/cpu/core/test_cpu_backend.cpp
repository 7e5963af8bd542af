// The CPU backend's batched operations: replicas are independent slices, the sampler is a pure
// function of (seed, iteration, stream), repeat() runs its body.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/philox.hpp"
#include "gladius/soft_bellman.hpp"
#include "host/cpu/mlp_reference.hpp"
#include "tests/cpu/core/test_support.hpp"

namespace gladius {
namespace {

TEST(CpuBackend, ForwardAndBackwardTreatReplicasIndependently) {
  auto backend = make_cpu_backend(2);
  const MlpLayout layout(MlpSpec{5, {12, 9}, 3});
  constexpr int kReplicas = 4, kRows = 13;
  const std::size_t in_stride = kRows * 5 + 7;  // a gap between replica inputs
  const auto params = test::random_vector<float>(kReplicas * layout.stride(), 71);
  const auto input = test::random_vector<float>(kReplicas * in_stride, 72);
  const auto grad_out = test::random_vector<float>(kReplicas * kRows * 3, 73);
  auto p = backend->allocate_array<float>(params.size());
  auto x = backend->allocate_array<float>(input.size());
  auto g = backend->allocate_array<float>(grad_out.size());
  auto h = backend->allocate_array<float>(kReplicas * kRows * layout.hidden_total());
  auto y = backend->allocate_array<float>(kReplicas * kRows * 3);
  auto gp = backend->allocate_array<float>(params.size());
  auto gx = backend->allocate_array<float>(kReplicas * kRows * 5);
  backend->copy_to_device(p.data(), params.data(), params.size() * sizeof(float));
  backend->copy_to_device(x.data(), input.data(), input.size() * sizeof(float));
  backend->copy_to_device(g.data(), grad_out.data(), grad_out.size() * sizeof(float));
  backend->mlp_forward(layout, kReplicas, kRows, p.data(), x.data(), in_stride, h.data(), y.data());
  backend->mlp_backward(layout, kReplicas, kRows, p.data(), x.data(), in_stride, h.data(), g.data(),
                        gp.data(), gx.data());
  for (int r = 0; r < kReplicas; ++r) {
    std::vector<float> h1(kRows * layout.hidden_total()), y1(kRows * 3), gp1(layout.stride()),
        gx1(kRows * 5);
    cpu::mlp_forward_reference<float>(layout, kRows, params.data() + r * layout.stride(),
                                      input.data() + r * in_stride, h1.data(), y1.data());
    cpu::mlp_backward_reference<float>(layout, kRows, params.data() + r * layout.stride(),
                                       input.data() + r * in_stride, h1.data(),
                                       grad_out.data() + r * kRows * 3, gp1.data(), gx1.data());
    for (int i = 0; i < kRows * 3; ++i) ASSERT_EQ(y.data()[r * kRows * 3 + i], y1[i]);
    for (std::size_t i = 0; i < layout.stride(); ++i) {
      ASSERT_EQ(gp.data()[r * layout.stride() + i], gp1[i]);
    }
    for (int i = 0; i < kRows * 5; ++i) ASSERT_EQ(gx.data()[r * kRows * 5 + i], gx1[i]);
  }
}

// A dataset whose every field tells the row it came from: obs[i][k] = 10 i + k, next_obs[i][k] =
// -(10 i + k), reward 0.5 i, mask i % 2, action i % actions.
struct NumberedDataset {
  NumberedDataset(int size, int dim, int actions)
      : obs(size * dim), next(size * dim), reward(size), mask(size), action(size) {
    for (int i = 0; i < size; ++i) {
      for (int k = 0; k < dim; ++k) {
        obs[i * dim + k] = static_cast<float>(i * 10 + k);
        next[i * dim + k] = static_cast<float>(-i * 10 - k);
      }
      reward[i] = 0.5f * static_cast<float>(i);
      mask[i] = static_cast<float>(i % 2);
      action[i] = i % actions;
    }
    view =
        DatasetView{size, dim, obs.data(), next.data(), action.data(), reward.data(), mask.data()};
  }
  std::vector<float> obs, next, reward, mask;
  std::vector<std::int32_t> action;
  DatasetView view;
};

TEST(CpuBackend, SamplerIsDeterministicAndGathersWholeTransitions) {
  auto backend = make_cpu_backend(1);
  constexpr int kSize = 50, kDim = 3, kBatch = 16, kReplicas = 2;
  const NumberedDataset data(kSize, kDim, 4);
  const DatasetView& view = data.view;
  const std::vector<float>&obs = data.obs, &next = data.next, &reward = data.reward,
        &mask = data.mask;
  const std::vector<std::int32_t>& action = data.action;
  const std::uint64_t seeds[kReplicas] = {7, 8};
  auto draw = [&](std::int64_t iteration, std::uint32_t stream) {
    std::vector<float> pair(kReplicas * 2 * kBatch * kDim), r(kReplicas * kBatch),
        m(kReplicas * kBatch);
    std::vector<std::int32_t> a(kReplicas * kBatch);
    backend->sample_transitions(view, SampleArgs{kReplicas, kBatch, seeds, &iteration, stream,
                                                 pair.data(), a.data(), r.data(), m.data()});
    return std::make_tuple(pair, a, r, m);
  };
  const auto first = draw(3, 1);
  EXPECT_EQ(first, draw(3, 1));
  EXPECT_NE(std::get<1>(first), std::get<1>(draw(4, 1)));
  EXPECT_NE(std::get<1>(first), std::get<1>(draw(3, 2)));
  const auto& [pair, a, r, m] = first;
  for (int rep = 0; rep < kReplicas; ++rep) {
    for (int i = 0; i < kBatch; ++i) {
      const int j = static_cast<int>(sample_index(seeds[rep], 3, 1, i, kSize));
      const float* s = &pair[(rep * 2 * kBatch + i) * kDim];
      const float* s2 = &pair[(rep * 2 * kBatch + kBatch + i) * kDim];
      EXPECT_EQ(s[0], obs[j * kDim]);
      EXPECT_EQ(s2[2], next[j * kDim + 2]);
      EXPECT_EQ(a[rep * kBatch + i], action[j]);
      EXPECT_EQ(r[rep * kBatch + i], reward[j]);
      EXPECT_EQ(m[rep * kBatch + i], mask[j]);
    }
  }
}

// Several streams in one call: each stream's rows are those of a one-stream call, placed as
// SampleArgs documents (the last stream's [s; s'] contiguous, the other streams' s' after it).
TEST(CpuBackend, SamplingSeveralStreamsPlacesEachStreamsBatch) {
  auto backend = make_cpu_backend(1);
  constexpr int kSize = 97, kDim = 3, kBatch = 5, kReplicas = 2, kStreams = 3;
  const NumberedDataset data(kSize, kDim, 3);
  const DatasetView& view = data.view;
  const std::uint64_t seeds[kReplicas] = {11, 12};
  const std::int64_t iteration = 9;
  const std::size_t block = std::size_t(kBatch) * kDim;
  std::vector<float> pair(kReplicas * 2 * kStreams * block), r(kStreams * kReplicas * kBatch),
      m(r.size());
  std::vector<std::int32_t> a(r.size());
  SampleArgs all{kReplicas,   kBatch,   seeds,    &iteration, 2,
                 pair.data(), a.data(), r.data(), m.data()};
  all.streams = kStreams;
  backend->sample_transitions(view, all);
  for (int j = 0; j < kStreams; ++j) {
    std::vector<float> one_pair(kReplicas * 2 * block), one_r(kReplicas * kBatch),
        one_m(one_r.size());
    std::vector<std::int32_t> one_a(one_r.size());
    backend->sample_transitions(
        view, SampleArgs{kReplicas, kBatch, seeds, &iteration, static_cast<std::uint32_t>(2 + j),
                         one_pair.data(), one_a.data(), one_r.data(), one_m.data()});
    for (int rep = 0; rep < kReplicas; ++rep) {
      const float* base = pair.data() + rep * 2 * kStreams * block;
      const float* one = one_pair.data() + rep * 2 * block;
      const std::size_t next_slot = kStreams + (j + 1) % kStreams;
      EXPECT_TRUE(std::equal(one, one + block, base + j * block)) << "s of stream " << j;
      EXPECT_TRUE(std::equal(one + block, one + 2 * block, base + next_slot * block))
          << "s' of stream " << j;
      const std::size_t meta = (std::size_t(j) * kReplicas + rep) * kBatch;
      for (int i = 0; i < kBatch; ++i) {
        EXPECT_EQ(a[meta + i], one_a[rep * kBatch + i]);
        EXPECT_EQ(r[meta + i], one_r[rep * kBatch + i]);
        EXPECT_EQ(m[meta + i], one_m[rep * kBatch + i]);
      }
    }
  }
}

TEST(CpuBackend, RepeatRunsTheBodyAndIncrementCounts) {
  auto backend = make_cpu_backend(1);
  auto counter = backend->allocate_array<std::int64_t>(1);
  backend->repeat(
      "count", [&] { backend->increment(counter.data()); }, 17);
  EXPECT_EQ(*counter.data(), 17);
}

TEST(CpuBackend, RefusesBadArguments) {
  auto backend = make_cpu_backend(1);
  const MlpLayout layout(MlpSpec{2, {4}, 2});
  float buffer[64] = {};
  EXPECT_THROW(backend->mlp_forward(layout, 1, 0, buffer, buffer, 0, buffer, buffer),
               std::invalid_argument);
  DescentArgs descent;
  descent.replicas = 1;
  descent.batch = 4;
  descent.actions = kMaxActions + 1;
  EXPECT_THROW(backend->soft_bellman_descent(descent), std::invalid_argument);
  EXPECT_THROW(make_backend("tpu"), std::invalid_argument);
}

}  // namespace
}  // namespace gladius
