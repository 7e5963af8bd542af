// validate() of every Backend operation's argument struct (gladius/backend.hpp): the one set of
// checks both backends run before an operation, each refusal naming the operation, the field,
// its value and what it must be. A backend adds only its own limits (the CUDA grid's replicas).
#include <stdexcept>
#include <string>

#include "gladius/adam.hpp"
#include "gladius/behavior_cloning.hpp"
#include "gladius/cql.hpp"
#include "gladius/optidice.hpp"
#include "gladius/sample_layout.hpp"
#include "gladius/soft_bellman.hpp"

namespace gladius {
namespace {

class ArgumentCheck {
 public:
  explicit ArgumentCheck(const char* operation) : operation_(operation) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw std::invalid_argument(std::string(operation_) + ": " + what);
  }
  void positive(const char* name, long long value) const {
    if (value <= 0) fail(std::string(name) + " must be > 0 (got " + std::to_string(value) + ")");
  }
  void pointer(const char* name, const void* p) const {
    if (p == nullptr) fail(std::string(name) + " must not be null");
  }
  // The shape every loss takes: R replicas of `batch` transitions over `actions` actions.
  void loss_shape(int replicas, int batch, int actions) const {
    positive("replicas", replicas);
    positive("batch", batch);
    if (actions <= 0 || actions > kMaxActions) {
      fail("actions must be in [1, " + std::to_string(kMaxActions) + "] (got " +
           std::to_string(actions) + ")");
    }
  }

 private:
  const char* operation_;
};

}  // namespace

void DescentArgs::validate() const {
  const ArgumentCheck check("soft_bellman_descent");
  check.loss_shape(replicas, batch, actions);
  check.pointer("lambda", lambda);
  check.pointer("q", q);
  check.pointer("xi", xi);
  check.pointer("action", action);
  check.pointer("reward", reward);
  check.pointer("mask", mask);
  check.pointer("grad_q", grad_q);
  check.pointer("metrics", metrics);
}

void AscentArgs::validate() const {
  const ArgumentCheck check("soft_bellman_ascent");
  check.loss_shape(replicas, batch, actions);
  check.pointer("lambda", lambda);
  check.pointer("q_next", q_next);
  check.pointer("xi", xi);
  check.pointer("action", action);
  check.pointer("mask", mask);
  check.pointer("grad_xi", grad_xi);
  check.pointer("metrics", metrics);
  const std::size_t packed = std::size_t(batch) * std::size_t(actions);
  if (q_next_replica_stride != 0 && q_next_replica_stride < packed) {
    check.fail("q_next_replica_stride must be 0 or at least batch * actions = " +
               std::to_string(packed) + " (got " + std::to_string(q_next_replica_stride) + ")");
  }
}

void CqlArgs::validate() const {
  const ArgumentCheck check("cql_loss");
  check.loss_shape(replicas, batch, actions);
  check.pointer("q", q);
  check.pointer("q_next", q_next);
  check.pointer("q_target_next", q_target_next);
  check.pointer("action", action);
  check.pointer("reward", reward);
  check.pointer("mask", mask);
  check.pointer("grad_q", grad_q);
  check.pointer("metrics", metrics);
}

void BehaviorCloningArgs::validate() const {
  const ArgumentCheck check("behavior_cloning_loss");
  check.loss_shape(replicas, batch, actions);
  check.pointer("logits", logits);
  check.pointer("action", action);
  check.pointer("grad_logits", grad_logits);
  check.pointer("loss_sum", loss_sum);
}

void OptiDiceArgs::validate() const {
  const ArgumentCheck check("optidice_loss");
  check.loss_shape(replicas, batch, actions);
  check.pointer("nu", nu);
  check.pointer("nu_init", nu_init);
  check.pointer("e", e);
  check.pointer("logits", logits);
  check.pointer("action", action);
  check.pointer("reward", reward);
  check.pointer("mask", mask);
  check.pointer("grad_nu", grad_nu);
  check.pointer("grad_nu_init", grad_nu_init);
  check.pointer("grad_e", grad_e);
  check.pointer("grad_logits", grad_logits);
  check.pointer("metrics", metrics);
}

void AdamArgs::validate() const {
  const ArgumentCheck check("adam_step");
  check.positive("replicas", replicas);
  check.positive("stride", static_cast<long long>(stride));
  check.pointer("params", params);
  check.pointer("grads", grads);
  check.pointer("m", m);
  check.pointer("v", v);
  check.pointer("step_size", step_size);
  check.pointer("step", step);
  check.pointer("schedule_clock", schedule_clock);
}

void SampleArgs::validate(const DatasetView& data) const {
  const ArgumentCheck check("sample_transitions");
  check.positive("replicas", replicas);
  check.positive("batch", batch);
  check.positive("streams", streams);
  check.positive("data.size", data.size);
  if (data.size > kMaxDatasetRows) {
    check.fail("data.size must be < 2^32 (got " + std::to_string(data.size) + ")");
  }
  check.positive("data.obs_dim", data.obs_dim);
  check.pointer("data.obs", data.obs);
  check.pointer("data.next_obs", data.next_obs);
  check.pointer("data.action", data.action);
  check.pointer("data.reward", data.reward);
  check.pointer("data.mask", data.mask);
  check.pointer("seeds", seeds);
  check.pointer("iteration", iteration);
  check.pointer("obs_pair", obs_pair);
  check.pointer("action", action);
  check.pointer("reward", reward);
  check.pointer("mask", mask);
}

}  // namespace gladius
