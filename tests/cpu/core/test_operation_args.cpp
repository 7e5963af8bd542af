// Every operation's argument struct refuses what its operation cannot run, naming the operation
// and the field (docs/DESIGN.md section 2.2), and the CPU backend refuses through it: each field
// a loss reads is checked, so a missing one is an error, never a read through null.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "gladius/backend.hpp"

namespace gladius {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

// Sets every pointer of a loss's arguments to valid storage and the shape to R 1, B 2, A 2.
struct Storage {
  std::vector<float> floats = std::vector<float>(256, 0.5f);
  std::vector<std::int32_t> actions = std::vector<std::int32_t>(8, 0);
  float* f() { return floats.data(); }
};

TEST(OperationArgs, EachLossNamesTheFirstMissingFieldOnBothPaths) {
  auto backend = make_cpu_backend(1);
  Storage st;
  DescentArgs descent{
      1,      2,      2,      0.9f,  st.f(), nullptr, st.f(), st.f(), st.actions.data(),
      st.f(), st.f(), st.f(), st.f()};
  EXPECT_EQ(message_of([&] { descent.validate(); }), "(accepted)");
  descent.grad_q = nullptr;
  EXPECT_EQ(message_of([&] { descent.validate(); }),
            "soft_bellman_descent: grad_q must not be null");
  EXPECT_EQ(message_of([&] { backend->soft_bellman_descent(descent); }),
            "soft_bellman_descent: grad_q must not be null");
  descent.actions = kMaxActions + 1;
  EXPECT_THAT(message_of([&] { backend->soft_bellman_descent(descent); }),
              HasSubstr("actions must be in [1, 64] (got 65)"));

  AscentArgs ascent{1, 2, 2, st.f(), st.f(), st.f(), st.actions.data(), st.f(), st.f(), st.f(), 1};
  EXPECT_THAT(message_of([&] { backend->soft_bellman_ascent(ascent); }),
              AllOf(HasSubstr("soft_bellman_ascent"), HasSubstr("q_next_replica_stride")));

  CqlArgs cql;
  cql.replicas = 1;
  cql.batch = 2;
  cql.actions = 2;
  EXPECT_EQ(message_of([&] { backend->cql_loss(cql); }), "cql_loss: q must not be null");

  OptiDiceArgs optidice;
  optidice.replicas = 1;
  optidice.batch = 0;
  optidice.actions = 2;
  EXPECT_EQ(message_of([&] { backend->optidice_loss(optidice); }),
            "optidice_loss: batch must be > 0 (got 0)");

  AdamArgs adam;
  adam.replicas = 1;
  adam.stride = 32;
  adam.params = adam.m = adam.v = st.f();
  adam.grads = st.f();
  EXPECT_EQ(message_of([&] { backend->adam_step(adam); }), "adam_step: step_size must not be null");
}

TEST(OperationArgs, BehaviorCloningNamesEachBadField) {
  auto backend = make_cpu_backend(1);
  Storage st;
  const auto valid = [&] {
    BehaviorCloningArgs a;
    a.replicas = 1;
    a.batch = 2;
    a.actions = 2;
    a.logits = st.f();
    a.action = st.actions.data();
    a.grad_logits = st.f() + 64;
    a.loss_sum = st.f() + 128;
    return a;
  };
  EXPECT_EQ(message_of([&] { valid().validate(); }), "(accepted)");
  EXPECT_EQ(message_of([&] { backend->behavior_cloning_loss(valid()); }), "(accepted)");

  struct Case {
    std::function<void(BehaviorCloningArgs&)> change;
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](BehaviorCloningArgs& a) { a.replicas = 0; }, "replicas must be > 0 (got 0)"},
      {[](BehaviorCloningArgs& a) { a.batch = 0; }, "batch must be > 0 (got 0)"},
      {[](BehaviorCloningArgs& a) { a.actions = 0; }, "actions must be in [1, 64] (got 0)"},
      {[](BehaviorCloningArgs& a) { a.actions = kMaxActions + 1; },
       "actions must be in [1, 64] (got 65)"},
      {[](BehaviorCloningArgs& a) { a.logits = nullptr; }, "logits must not be null"},
      {[](BehaviorCloningArgs& a) { a.action = nullptr; }, "action must not be null"},
      {[](BehaviorCloningArgs& a) { a.grad_logits = nullptr; }, "grad_logits must not be null"},
      {[](BehaviorCloningArgs& a) { a.loss_sum = nullptr; }, "loss_sum must not be null"},
  };
  for (const Case& c : cases) {
    BehaviorCloningArgs a = valid();
    c.change(a);
    const std::string expected = "behavior_cloning_loss: " + c.message;
    EXPECT_EQ(message_of([&] { a.validate(); }), expected);
    EXPECT_EQ(message_of([&] { backend->behavior_cloning_loss(a); }), expected);
  }
}

TEST(OperationArgs, TheSamplerRefusesAnEmptyOrOversizedDataset) {
  auto backend = make_cpu_backend(1);
  Storage st;
  std::uint64_t seed = 0;
  std::int64_t iteration = 0;
  SampleArgs args{1, 2, &seed, &iteration, 0, st.f(), st.actions.data(), st.f(), st.f()};
  DatasetView view{0, 1, st.f(), st.f(), st.actions.data(), st.f(), st.f()};
  EXPECT_EQ(message_of([&] { backend->sample_transitions(view, args); }),
            "sample_transitions: data.size must be > 0 (got 0)");
  view.size = kMaxDatasetRows + 1;
  EXPECT_THAT(message_of([&] { args.validate(view); }), HasSubstr("data.size must be < 2^32"));
  view.size = 4;
  view.next_obs = nullptr;
  EXPECT_EQ(message_of([&] { backend->sample_transitions(view, args); }),
            "sample_transitions: data.next_obs must not be null");
}

TEST(SampleLayout, StreamRowsFollowTheRule) {
  // Three streams of 4 rows of 2 floats: s rows at 0, 4, 8; s' rows of stream j at
  // (3 + (j + 1) % 3) * 4 = 16, 20, 12 (the last stream's [s; s'] contiguous, the others' s'
  // after it).
  const SampleLayout layout{4, 2, 3};
  EXPECT_EQ(layout.replica_floats(), 2u * 3 * 4 * 2);
  EXPECT_EQ(layout.obs_row(2), 8u);
  EXPECT_EQ(layout.next_obs_row(0), 16u);
  EXPECT_EQ(layout.next_obs_row(1), 20u);
  EXPECT_EQ(layout.next_obs_row(2), 12u);
  EXPECT_EQ(layout.obs_row(2) + 4, layout.next_obs_row(2));       // last stream's [s; s']
  EXPECT_EQ(layout.next_obs_row(0) + 4, layout.next_obs_row(1));  // the others' s' in a row
  EXPECT_EQ(layout.meta_offset(2, 1, 5), (2u * 5 + 1) * 4);
}

}  // namespace
}  // namespace gladius
