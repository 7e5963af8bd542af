// Policies of a trained Q network: greedy argmax_a Q and softmax(Q / lambda), every active
// slot's observation in one forward on the backend.
#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/soft_bellman.hpp"
#include "host/eval/policy_rng.hpp"

namespace gladius {
namespace {

class QPolicy final : public BatchPolicy {
 public:
  QPolicy(Backend& backend, const MlpLayout& layout, std::span<const float> q_params,
          QPolicyKind kind, float lambda, int num_slots)
      : backend_(backend),
        layout_(layout),
        kind_(kind),
        lambda_(lambda),
        slots_(num_slots),
        seeds_(static_cast<std::size_t>(num_slots), 0),
        steps_(static_cast<std::size_t>(num_slots), 0) {
    if (q_params.size() != layout.stride()) {
      throw std::invalid_argument("Q policy: expected " + std::to_string(layout.stride()) +
                                  " parameters for a " + layout.spec().describe() +
                                  " network, got " + std::to_string(q_params.size()));
    }
    if (num_slots < 1) throw std::invalid_argument("Q policy: num_slots must be >= 1");
    if (kind == QPolicyKind::kSoftmax && !(lambda > 0.0f)) {
      throw std::invalid_argument("softmax policy: lambda must be positive, got " +
                                  std::to_string(lambda));
    }
    // Buffers sized for every slot once: a forward per step must not allocate (on CUDA an
    // allocation synchronises the device).
    const auto rows = static_cast<std::size_t>(num_slots);
    params_ = backend.allocate_array<float>(q_params.size());
    backend.copy_to_device(params_.data(), q_params.data(), q_params.size() * sizeof(float));
    input_ =
        backend.allocate_array<float>(rows * static_cast<std::size_t>(layout.spec().input_dim));
    hidden_ = backend.allocate_array<float>(std::max<std::size_t>(1, rows * layout.hidden_total()));
    output_ =
        backend.allocate_array<float>(rows * static_cast<std::size_t>(layout.spec().output_dim));
    host_input_.resize(input_.size());
    host_output_.resize(output_.size());
    pi_.resize(static_cast<std::size_t>(layout.spec().output_dim));
    backend.synchronize();  // the upload may be asynchronous; q_params need not outlive this
  }

  int num_slots() const override { return slots_; }

  void begin_episode(int slot, std::uint64_t seed) override {
    seeds_.at(static_cast<std::size_t>(slot)) = seed;
    steps_.at(static_cast<std::size_t>(slot)) = 0;
  }

  void act(std::span<const float> observations, std::span<const std::uint8_t> active,
           std::span<int> actions) override {
    const auto dim = static_cast<std::size_t>(layout_.spec().input_dim);
    const int num_actions = layout_.spec().output_dim;
    // Gather the active rows so the forward covers only episodes in flight.
    rows_.clear();
    for (std::size_t i = 0; i < static_cast<std::size_t>(slots_); ++i) {
      if (!active[i]) continue;
      std::copy_n(observations.begin() + static_cast<std::ptrdiff_t>(i * dim), dim,
                  host_input_.begin() + static_cast<std::ptrdiff_t>(rows_.size() * dim));
      rows_.push_back(i);
    }
    if (rows_.empty()) return;
    const int n = static_cast<int>(rows_.size());
    backend_.copy_to_device(input_.data(), host_input_.data(), rows_.size() * dim * sizeof(float));
    backend_.mlp_forward(layout_, 1, n, params_.data(), input_.data(), 0, hidden_.data(),
                         output_.data());
    backend_.copy_to_host(host_output_.data(), output_.data(),
                          rows_.size() * static_cast<std::size_t>(num_actions) * sizeof(float));
    for (std::size_t j = 0; j < rows_.size(); ++j) {
      const std::size_t slot = rows_[j];
      const float* q = host_output_.data() + j * static_cast<std::size_t>(num_actions);
      if (kind_ == QPolicyKind::kGreedy) {
        actions[slot] = static_cast<int>(std::max_element(q, q + num_actions) - q);
      } else {
        soft_policy(q, num_actions, lambda_, pi_.data());
        const Philox4x32 bits =
            eval::policy_draw(seeds_[slot], eval::PolicyStream::kSoftmax, steps_[slot]++);
        actions[slot] =
            eval::sample_categorical(pi_.data(), num_actions, eval::unit_interval(bits.v[0]));
      }
    }
  }

  std::string name() const override {
    return kind_ == QPolicyKind::kGreedy ? "greedy"
                                         : "softmax (lambda " + std::to_string(lambda_) + ")";
  }

 private:
  Backend& backend_;
  MlpLayout layout_;
  QPolicyKind kind_;
  float lambda_;
  int slots_;
  std::vector<std::uint64_t> seeds_;
  std::vector<std::uint64_t> steps_;
  DeviceArray<float> params_, input_, hidden_, output_;
  std::vector<float> host_input_, host_output_, pi_;
  std::vector<std::size_t> rows_;
};

}  // namespace

void check_q_network_fits(const MlpSpec& spec, std::string_view env_id, const std::string& origin) {
  const std::unique_ptr<Env> env = make_env(env_id);
  if (spec.input_dim != env->observation_dim() || spec.output_dim != env->num_actions()) {
    throw std::invalid_argument(
        origin + ": the Q network (" + spec.describe() + ") takes obs dim " +
        std::to_string(spec.input_dim) + " and scores " + std::to_string(spec.output_dim) +
        " actions, but " + std::string(env_id) + " has obs dim " +
        std::to_string(env->observation_dim()) + " and " + std::to_string(env->num_actions()) +
        " actions; evaluate it in the environment its dataset came from");
  }
}

QPolicyKind parse_q_policy_kind(std::string_view name) {
  if (name == "greedy") return QPolicyKind::kGreedy;
  if (name == "softmax") return QPolicyKind::kSoftmax;
  throw std::invalid_argument("unknown Q policy '" + std::string(name) +
                              "'; expected greedy or softmax");
}

std::unique_ptr<BatchPolicy> make_q_policy(Backend& backend, const MlpLayout& layout,
                                           std::span<const float> q_params, QPolicyKind kind,
                                           float lambda, int num_slots) {
  return std::make_unique<QPolicy>(backend, layout, q_params, kind, lambda, num_slots);
}

}  // namespace gladius
