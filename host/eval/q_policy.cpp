// Policies of trained Q networks: greedy argmax_a Q and softmax(Q / lambda), every slot's
// observation (of every replica) in one forward on the backend.
#include <algorithm>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "gladius/envs.hpp"
#include "gladius/evaluation.hpp"
#include "gladius/soft_bellman.hpp"
#include "gladius/support_filter.hpp"
#include "host/eval/policy_rng.hpp"

namespace gladius {
namespace {

// R replicas' Q networks, slots_per_replica slots each: slot s belongs to replica
// s / slots_per_replica. Every act() runs one forward over all slots of all replicas (slots
// without an episode compute a row that is ignored), so the number of rows never depends on
// which episodes are still running, and a replica's rows are computed exactly as alone. With a
// behaviour filter, a second forward of the behaviour network over the same rows. With an
// ensemble of M members per replica, each member's forward reads its own copy of the replica's
// rows (one forward of R x M networks) and the replica acts on the members' mean Q, summed in
// member order.
class QPolicy final : public BatchPolicy {
 public:
  QPolicy(Backend& backend, const MlpLayout& layout, std::span<const float> q_params,
          QPolicyKind kind, std::vector<float> lambdas, int slots_per_replica,
          const SupportFilter* filter, int members)
      : backend_(backend),
        layout_(layout),
        kind_(kind),
        lambdas_(std::move(lambdas)),
        replicas_(static_cast<int>(lambdas_.size())),
        members_(members),
        per_replica_(slots_per_replica),
        slots_(replicas_ * slots_per_replica),
        seeds_(static_cast<std::size_t>(std::max(slots_, 0)), 0),
        steps_(static_cast<std::size_t>(std::max(slots_, 0)), 0) {
    if (replicas_ < 1) throw std::invalid_argument("Q policy: needs at least one replica");
    if (members_ < 1)
      throw std::invalid_argument("Q policy: an ensemble needs at least one member");
    const std::size_t networks = static_cast<std::size_t>(replicas_) * members_;
    if (q_params.size() != layout.stride() * networks) {
      throw std::invalid_argument("Q policy: expected " +
                                  std::to_string(layout.stride() * networks) + " parameters (" +
                                  std::to_string(networks) + " x " + layout.spec().describe() +
                                  "), got " + std::to_string(q_params.size()));
    }
    if (slots_per_replica < 1) throw std::invalid_argument("Q policy: num_slots must be >= 1");
    for (float lambda : lambdas_) {
      if (kind == QPolicyKind::kSoftmax && !(lambda > 0.0f)) {
        throw std::invalid_argument("softmax policy: lambda must be positive, got " +
                                    std::to_string(lambda));
      }
    }
    // Buffers sized for every slot once: a forward per step must not allocate (on CUDA an
    // allocation synchronises the device).
    const auto rows = static_cast<std::size_t>(slots_);
    const std::size_t member_rows = rows * static_cast<std::size_t>(members_);
    params_ = backend.allocate_array<float>(q_params.size());
    backend.copy_to_device(params_.data(), q_params.data(), q_params.size() * sizeof(float));
    input_ = backend.allocate_array<float>(member_rows *
                                           static_cast<std::size_t>(layout.spec().input_dim));
    hidden_ = backend.allocate_array<float>(
        std::max<std::size_t>(1, member_rows * layout.hidden_total()));
    output_ = backend.allocate_array<float>(member_rows *
                                            static_cast<std::size_t>(layout.spec().output_dim));
    host_output_.resize(output_.size());
    if (members_ > 1) {
      member_input_.resize(input_.size());
      mean_q_.resize(rows * static_cast<std::size_t>(layout.spec().output_dim));
    }
    pi_.resize(static_cast<std::size_t>(layout.spec().output_dim));
    if (filter != nullptr) set_filter(*filter, rows);
    backend.synchronize();  // the uploads may be asynchronous; the params need not outlive this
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
    const auto slots = static_cast<std::size_t>(slots_);
    if (std::none_of(active.begin(), active.begin() + static_cast<std::ptrdiff_t>(slots),
                     [](std::uint8_t a) { return a != 0; })) {
      return;
    }
    const std::size_t block = static_cast<std::size_t>(per_replica_) * dim;
    if (members_ == 1) {
      backend_.copy_to_device(input_.data(), observations.data(), slots * dim * sizeof(float));
    } else {
      // Member m of replica r is network r * M + m; its rows are a copy of replica r's.
      for (int r = 0; r < replicas_; ++r) {
        for (int m = 0; m < members_; ++m) {
          std::copy_n(observations.data() + r * block, block,
                      member_input_.data() + (static_cast<std::size_t>(r) * members_ + m) * block);
        }
      }
      backend_.copy_to_device(input_.data(), member_input_.data(),
                              member_input_.size() * sizeof(float));
    }
    backend_.mlp_forward(layout_, replicas_ * members_, per_replica_, params_.data(), input_.data(),
                         block, hidden_.data(), output_.data());
    backend_.copy_to_host(host_output_.data(), output_.data(), host_output_.size() * sizeof(float));
    const float* q_rows = members_ == 1 ? host_output_.data() : mean_member_q(num_actions);
    if (filtered_) {
      // Replica r's rows are its first member's copy.
      backend_.mlp_forward(*behavior_layout_, replicas_, per_replica_, behavior_params_.data(),
                           input_.data(), block * static_cast<std::size_t>(members_),
                           behavior_hidden_.data(), behavior_output_.data());
      backend_.copy_to_host(host_logits_.data(), behavior_output_.data(),
                            slots * static_cast<std::size_t>(num_actions) * sizeof(float));
    }
    for (std::size_t slot = 0; slot < slots; ++slot) {
      if (!active[slot]) continue;
      const std::size_t row = slot * static_cast<std::size_t>(num_actions);
      const float* q = q_rows + row;
      const std::size_t replica = slot / static_cast<std::size_t>(per_replica_);
      const float tau = filtered_ ? tau_[replica] : 0.0f;
      if (kind_ == QPolicyKind::kGreedy) {
        actions[slot] = tau > 0.0f
                            ? filtered_greedy_action(q, host_logits_.data() + row, num_actions, tau)
                            : static_cast<int>(std::max_element(q, q + num_actions) - q);
      } else {
        if (tau > 0.0f) {
          filtered_soft_policy(q, host_logits_.data() + row, num_actions, lambdas_[replica], tau,
                               pi_.data());
        } else {
          soft_policy(q, num_actions, lambdas_[replica], pi_.data());
        }
        const Philox4x32 bits =
            eval::policy_draw(seeds_[slot], eval::PolicyStream::kSoftmax, steps_[slot]++);
        actions[slot] =
            eval::sample_categorical(pi_.data(), num_actions, eval::unit_interval(bits.v[0]));
      }
    }
  }

  std::string name() const override {
    std::string filter;
    if (filtered_) {
      const bool one_tau =
          std::all_of(tau_.begin(), tau_.end(), [&](float t) { return t == tau_.front(); });
      filter = one_tau ? " within the data's actions (tau " + std::to_string(tau_.front()) + ")"
                       : std::string(" within the data's actions (each replica's tau)");
    }
    const std::string ensemble =
        members_ > 1 ? " of the mean Q of " + std::to_string(members_) + " networks" : "";
    return base_name() + ensemble + filter;
  }

 private:
  // The members' mean Q of every slot, members added in order then divided by M.
  const float* mean_member_q(int num_actions) {
    const std::size_t per_block = static_cast<std::size_t>(per_replica_) * num_actions;
    for (int r = 0; r < replicas_; ++r) {
      float* mean = mean_q_.data() + static_cast<std::size_t>(r) * per_block;
      const float* first = host_output_.data() + static_cast<std::size_t>(r) * members_ * per_block;
      std::copy_n(first, per_block, mean);
      for (int m = 1; m < members_; ++m) {
        const float* member = first + static_cast<std::size_t>(m) * per_block;
        for (std::size_t i = 0; i < per_block; ++i) mean[i] += member[i];
      }
      const float scale = 1.0f / static_cast<float>(members_);
      for (std::size_t i = 0; i < per_block; ++i) mean[i] *= scale;
    }
    return mean_q_.data();
  }

  void set_filter(const SupportFilter& f, std::size_t rows) {
    behavior_layout_.emplace(f.spec);
    const MlpSpec& q_spec = layout_.spec();
    if (f.spec.input_dim != q_spec.input_dim || f.spec.output_dim != q_spec.output_dim) {
      throw std::invalid_argument("support filter: the behaviour network (" + f.spec.describe() +
                                  ") must read and score what the Q network (" + q_spec.describe() +
                                  ") does");
    }
    if (f.params.size() != behavior_layout_->stride() * static_cast<std::size_t>(replicas_)) {
      throw std::invalid_argument("support filter: expected " +
                                  std::to_string(behavior_layout_->stride() * replicas_) +
                                  " behaviour parameters, got " + std::to_string(f.params.size()));
    }
    if (f.tau.size() != static_cast<std::size_t>(replicas_)) {
      throw std::invalid_argument("support filter: expected one tau per replica (" +
                                  std::to_string(replicas_) + "), got " +
                                  std::to_string(f.tau.size()));
    }
    for (float t : f.tau) {
      if (!(t >= 0.0f && t <= 1.0f)) {
        throw std::invalid_argument("support filter: tau must lie in [0, 1], got " +
                                    std::to_string(t));
      }
    }
    tau_ = f.tau;
    filtered_ = true;
    behavior_params_ = backend_.allocate_array<float>(f.params.size());
    backend_.copy_to_device(behavior_params_.data(), f.params.data(),
                            f.params.size() * sizeof(float));
    behavior_hidden_ = backend_.allocate_array<float>(
        std::max<std::size_t>(1, rows * behavior_layout_->hidden_total()));
    behavior_output_ =
        backend_.allocate_array<float>(rows * static_cast<std::size_t>(q_spec.output_dim));
    host_logits_.resize(behavior_output_.size());
  }

  std::string base_name() const {
    if (kind_ == QPolicyKind::kGreedy) return "greedy";
    const bool one_lambda = std::all_of(lambdas_.begin(), lambdas_.end(),
                                        [&](float l) { return l == lambdas_.front(); });
    return one_lambda ? "softmax (lambda " + std::to_string(lambdas_.front()) + ")"
                      : std::string("softmax (each replica's lambda)");
  }

  Backend& backend_;
  MlpLayout layout_;
  QPolicyKind kind_;
  std::vector<float> lambdas_;
  int replicas_;
  int members_;
  int per_replica_;
  int slots_;
  std::vector<std::uint64_t> seeds_;
  std::vector<std::uint64_t> steps_;
  DeviceArray<float> params_, input_, hidden_, output_;
  std::vector<float> host_output_, pi_;
  std::vector<float> member_input_, mean_q_;  // with an ensemble only
  // The behaviour filter, when given.
  bool filtered_ = false;
  std::optional<MlpLayout> behavior_layout_;
  std::vector<float> tau_;
  DeviceArray<float> behavior_params_, behavior_hidden_, behavior_output_;
  std::vector<float> host_logits_;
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
                                           float lambda, int num_slots, const SupportFilter* filter,
                                           int members) {
  return std::make_unique<QPolicy>(backend, layout, q_params, kind, std::vector<float>{lambda},
                                   num_slots, filter, members);
}

std::unique_ptr<BatchPolicy> make_replica_q_policy(Backend& backend, const MlpLayout& layout,
                                                   std::span<const float> q_params,
                                                   QPolicyKind kind, std::vector<float> lambdas,
                                                   int slots_per_replica,
                                                   const SupportFilter* filter, int members) {
  return std::make_unique<QPolicy>(backend, layout, q_params, kind, std::move(lambdas),
                                   slots_per_replica, filter, members);
}

}  // namespace gladius
