// Backend::ascent_gradient as every backend runs it by default (the CPU backend): a clear
// refusal of an output buffer the loss does not read, and of a network whose outputs are not the
// loss's actions. Its numbers are the Off-GLADIUS trainer's
// (tests/cpu/core/test_convergence.cpp and the trainer tests) and the CUDA backend's fused
// kernel is compared with it in tests/gpu/test_ascent_gradient.cpp.
#include <gtest/gtest.h>

#include <stdexcept>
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

}  // namespace
}  // namespace gladius
