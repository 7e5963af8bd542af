// Backend::ascent_gradient as every backend runs it by default (the CPU backend): a clear
// refusal of an output buffer the loss does not read, and of a network whose outputs are not the
// loss's actions. And Backend::ascent_update's default: exactly ascent_gradient then adam_step,
// and its refusal of an Adam step that is not on the gradient just computed. Its numbers are the
// Off-GLADIUS trainer's (tests/cpu/core/test_convergence.cpp and the trainer tests) and the CUDA
// backend's fused kernel is compared with it in tests/gpu/test_ascent_gradient.cpp.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/mlp.hpp"

namespace gladius {
namespace {

TEST(BackendAscentGradient, RefusesBuffersTheLossCannotUse) {
  auto cpu = make_cpu_backend();
  const MlpLayout layout(MlpSpec{3, {5}, 2});
  std::vector<float> buffer(1024, 0.0f);
  std::vector<std::int32_t> action(8, 0);
  float* x = buffer.data();
  AscentArgs loss;
  loss.replicas = 1;
  loss.batch = 4;
  loss.actions = 2;
  loss.lambda = x;
  loss.q_next = x;
  loss.xi = x + 100;
  loss.action = action.data();
  loss.mask = x;
  loss.grad_xi = x + 200;
  loss.metrics = x + 300;
  try {
    cpu->ascent_gradient(layout, x, x, 0, x + 400, x + 500, loss, x + 600);
    FAIL() << "a mismatched output buffer was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("loss.xi"), std::string::npos) << e.what();
  }
  // The network's outputs are not the loss's actions.
  AscentArgs three = loss;
  three.actions = 3;
  try {
    cpu->ascent_gradient(layout, x, x, 0, x + 400, x + 100, three, x + 600);
    FAIL() << "a layout with 2 outputs was accepted for a 3-action loss";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("output_dim"), std::string::npos) << e.what();
  }
}

// The buffers of one xi update on the CPU backend, from fixed random values.
struct CpuUpdate {
  MlpLayout layout{MlpSpec{3, {6, 5}, 2}};
  int replicas = 2, batch = 12;
  std::vector<float> params, input, q_next, lambda{1.0f, 0.3f}, mask, metrics, hidden, xi, grad_xi,
      grads, m, v;
  std::vector<std::int32_t> action;
  std::vector<StepSize> step_size{StepSize{1e-2f, 0.0f, 0, 0}, StepSize{3e-3f, 2.0f, 1, 0}};
  std::vector<std::int64_t> counters{4, 9};

  CpuUpdate() {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    const auto fill = [&](std::vector<float>& x, std::size_t n) {
      x.resize(n);
      for (float& e : x) e = u(rng);
    };
    const std::size_t R = replicas, B = batch, stride = layout.stride();
    fill(params, R * stride);
    fill(input, R * B * 3);
    fill(q_next, R * B * 2);
    fill(m, R * stride);
    fill(v, R * stride);
    for (float& e : v) e = e * e;  // second moments are non-negative
    mask.assign(R * B, 1.0f);
    metrics.assign(R * kNumMetrics, 0.0f);
    hidden.assign(R * B * layout.hidden_total(), 0.0f);
    xi.assign(R * B * 2, 0.0f);
    grad_xi.assign(R * B * 2, 0.0f);
    grads.assign(R * stride, 0.0f);
    for (std::size_t i = 0; i < R * B; ++i) action.push_back(std::int32_t(i % 2));
  }

  AscentArgs loss() {
    AscentArgs a;
    a.replicas = replicas;
    a.batch = batch;
    a.actions = 2;
    a.lambda = lambda.data();
    a.q_next = q_next.data();
    a.xi = xi.data();
    a.action = action.data();
    a.mask = mask.data();
    a.grad_xi = grad_xi.data();
    a.metrics = metrics.data();
    return a;
  }

  AdamArgs adam() {
    return AdamArgs{replicas,        layout.stride(),    params.data(),    grads.data(),
                    m.data(),        v.data(),           step_size.data(), AdamConfig{},
                    counters.data(), counters.data() + 1};
  }
};

TEST(BackendAscentUpdate, IsAscentGradientThenAdamStep) {
  auto cpu = make_cpu_backend();
  CpuUpdate fused, separate;
  for (int step = 0; step < 2; ++step) {
    cpu->ascent_update(fused.layout, fused.input.data(), 0, fused.hidden.data(), fused.xi.data(),
                       fused.loss(), fused.grads.data(), fused.adam());
    cpu->ascent_gradient(separate.layout, separate.params.data(), separate.input.data(), 0,
                         separate.hidden.data(), separate.xi.data(), separate.loss(),
                         separate.grads.data());
    cpu->adam_step(separate.adam());
  }
  EXPECT_EQ(fused.params, separate.params);
  EXPECT_EQ(fused.m, separate.m);
  EXPECT_EQ(fused.v, separate.v);
  EXPECT_EQ(fused.grads, separate.grads);
  EXPECT_EQ(fused.counters, (std::vector<std::int64_t>{6, 9}));
  EXPECT_NE(fused.params, CpuUpdate().params) << "the update changed nothing";
}

TEST(BackendAscentUpdate, RefusesAnAdamStepOnAnotherGradient) {
  auto cpu = make_cpu_backend();
  CpuUpdate u;
  const auto refusal = [&](const AdamArgs& adam, float* grads) {
    try {
      cpu->ascent_update(u.layout, u.input.data(), 0, u.hidden.data(), u.xi.data(), u.loss(), grads,
                         adam);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  std::vector<float> other(u.grads.size());
  EXPECT_NE(refusal(u.adam(), other.data()).find("adam.grads"), std::string::npos);
  AdamArgs one = u.adam();
  one.replicas = 1;
  EXPECT_NE(refusal(one, u.grads.data()).find("adam.replicas"), std::string::npos);
  AdamArgs wide = u.adam();
  wide.stride += 4;
  EXPECT_NE(refusal(wide, u.grads.data()).find("adam.stride"), std::string::npos);
  AdamArgs no_v = u.adam();
  no_v.v = nullptr;
  EXPECT_NE(refusal(no_v, u.grads.data()).find("adam.v"), std::string::npos);
  EXPECT_EQ(u.counters, (std::vector<std::int64_t>{4, 9})) << "a refused update ran";
  EXPECT_EQ(u.xi, std::vector<float>(u.xi.size(), 0.0f)) << "a refused update ran the forward";
}

}  // namespace
}  // namespace gladius
