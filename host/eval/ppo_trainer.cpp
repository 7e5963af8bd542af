// PPO with the clipped surrogate (Schulman et al. 2017), as stable-baselines3 runs it with its
// defaults on one environment (gladius/ppo.hpp lists them).
//
// Per minibatch of M rows with normalised advantages A and ratio rho = pi(a|s) / pi_old(a|s):
//   L = -mean min(rho A, clip(rho, 1-eps, 1+eps) A) + c_v mean (V(s) - R)^2
//   dL/dlogpi(a|s) = -rho A / M where the unclipped term is the minimum (or rho is in range),
//                    else 0;  dlogpi(a|s)/dlogits_j = [j == a] - pi_j
//   dL/dV(s)       = 2 c_v (V(s) - R) / M
#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "gladius/adam.hpp"
#include "gladius/envs.hpp"
#include "gladius/ppo.hpp"
#include "gladius/soft_bellman.hpp"
#include "host/eval/host_mlp.hpp"
#include "host/eval/policy_rng.hpp"

namespace gladius {
namespace {

constexpr float kHiddenGain = 1.41421356f;  // sqrt(2), SB3's gain for hidden layers
constexpr float kPolicyOutputGain = 0.01f;  // near-uniform initial policy
constexpr float kValueOutputGain = 1.0f;

// Orthogonal init with one gain for the hidden layers and another for the output layer: the
// output weights are an orthogonal matrix too, so rescaling them changes only the gain.
void init_network(eval::HostMlp& net, std::uint64_t seed, float output_gain) {
  orthogonal_init(net.layout(), seed, kHiddenGain, net.params().data());
  const LayerSlice& out = net.layout().layers().back();
  const auto n = static_cast<std::size_t>(out.in) * static_cast<std::size_t>(out.out);
  for (std::size_t i = 0; i < n; ++i) {
    net.params()[out.weight_offset + i] *= output_gain / kHiddenGain;
  }
}

struct AdamState {
  std::vector<float> m, v;
  explicit AdamState(std::size_t n) : m(n, 0.0f), v(n, 0.0f) {}
  void step(std::vector<float>& params, const std::vector<float>& grad, float lr,
            const AdamConfig& c, long long t) {
    const float bias1 = adam_bias_correction(c.beta1, t);
    const float bias2 = adam_bias_correction(c.beta2, t);
    for (std::size_t i = 0; i < params.size(); ++i) {
      adam_update(params[i], m[i], v[i], grad[i], lr, c.beta1, c.beta2, c.eps, bias1, bias2);
    }
  }
};

double log_prob(const float* logits, int n, int action) {
  double m = logits[0];
  for (int j = 1; j < n; ++j) m = std::max(m, static_cast<double>(logits[j]));
  double sum = 0;
  for (int j = 0; j < n; ++j) sum += std::exp(static_cast<double>(logits[j]) - m);
  return static_cast<double>(logits[action]) - m - std::log(sum);
}

class PpoRun {
 public:
  explicit PpoRun(const PpoConfig& c)
      : c_(c),
        env_(make_env(c.env_id)),
        dim_(env_->observation_dim()),
        actions_(env_->num_actions()),
        actor_(MlpSpec{dim_, c.hidden, actions_}),
        critic_(MlpSpec{dim_, c.hidden, 1}),
        actor_adam_(actor_.params().size()),
        critic_adam_(critic_.params().size()) {
    init_network(actor_, c.seed * 2 + 1, kPolicyOutputGain);
    init_network(critic_, c.seed * 2 + 2, kValueOutputGain);
    adam_.eps = c.adam_eps;
    const auto n = static_cast<std::size_t>(c.n_steps);
    obs_.resize(n * static_cast<std::size_t>(dim_));
    action_.resize(n);
    reward_.resize(n);
    episode_start_.resize(n);
    value_.resize(n);
    logp_.resize(n);
    advantage_.resize(n);
    return_.resize(n);
  }

  PpoPolicyFile run(const std::function<void(const PpoProgress&)>& on_rollout) {
    const auto begin = std::chrono::steady_clock::now();
    current_ = env_->reset(c_.seed);
    bool starts_episode = true;
    bool stop = false;
    while (!stop) {
      int filled = 0;
      for (; filled < c_.n_steps; ++filled) {
        record_step(filled, starts_episode);
        starts_episode = last_step_ended_;
        if (reached_target() || steps_ >= c_.max_steps) {
          stop = true;
          break;
        }
      }
      // A rollout cut by the stopping rule is not learned from: the saved policy is the one
      // that produced the episodes the rule judged.
      if (stop) break;
      finish_rollout(starts_episode);
      update();
      if (on_rollout) {
        on_rollout(PpoProgress{
            steps_, episodes_, recent_mean(),
            std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count()});
      }
    }
    PpoPolicyFile out;
    out.env_id = c_.env_id;
    out.policy_spec = actor_.layout().spec();
    out.value_spec = critic_.layout().spec();
    out.policy_params = actor_.params();
    out.value_params = critic_.params();
    out.steps = steps_;
    out.episodes = episodes_;
    out.recent_mean_return = recent_mean();
    out.target_return = c_.target_return;
    out.reached_target = reached_target();
    out.seed = c_.seed;
    return out;
  }

 private:
  float value_of(const std::vector<float>& obs) {
    float v = 0;
    critic_.forward(obs.data(), 1, &v);
    return v;
  }

  void record_step(int t, bool starts_episode) {
    const auto row = static_cast<std::size_t>(t) * static_cast<std::size_t>(dim_);
    std::copy(current_.begin(), current_.end(), obs_.begin() + static_cast<std::ptrdiff_t>(row));
    std::vector<float> logits(static_cast<std::size_t>(actions_));
    std::vector<float> pi(logits.size());
    actor_.forward(current_.data(), 1, logits.data());
    soft_policy(logits.data(), actions_, 1.0f, pi.data());
    const Philox4x32 bits = eval::policy_draw(c_.seed, eval::PolicyStream::kPpoAction, draws_++);
    const int a = eval::sample_categorical(pi.data(), actions_, eval::unit_interval(bits.v[0]));
    const auto i = static_cast<std::size_t>(t);
    action_[i] = a;
    logp_[i] = log_prob(logits.data(), actions_, a);
    value_[i] = value_of(current_);
    episode_start_[i] = starts_episode ? 1 : 0;

    StepResult r = env_->step(a);
    ++steps_;
    double reward = r.reward;
    // A time limit is not a terminal state: bootstrap from the value of where it cut (SB3).
    if (r.truncated && !r.terminated) reward += c_.gamma * value_of(r.observation);
    reward_[i] = reward;
    episode_return_ += r.reward;
    last_step_ended_ = r.terminated || r.truncated;
    if (last_step_ended_) {
      recent_.push_back(episode_return_);
      if (static_cast<int>(recent_.size()) > c_.window) recent_.pop_front();
      ++episodes_;
      episode_return_ = 0;
      current_ = env_->reset();
    } else {
      current_ = std::move(r.observation);
    }
  }

  double recent_mean() const {
    if (recent_.empty()) return std::numeric_limits<double>::quiet_NaN();
    return std::accumulate(recent_.begin(), recent_.end(), 0.0) /
           static_cast<double>(recent_.size());
  }

  bool reached_target() const {
    return static_cast<int>(recent_.size()) >= c_.window && recent_mean() >= c_.target_return;
  }

  // GAE(lambda) advantages and the value targets R = A + V, as SB3's RolloutBuffer.
  void finish_rollout(bool last_starts_episode) {
    const double last_value = value_of(current_);
    double gae = 0;
    for (int t = c_.n_steps - 1; t >= 0; --t) {
      const auto i = static_cast<std::size_t>(t);
      const bool last = t == c_.n_steps - 1;
      const double next_non_terminal =
          1.0 - (last ? (last_starts_episode ? 1.0 : 0.0) : episode_start_[i + 1]);
      const double next_value = last ? last_value : value_[i + 1];
      const double delta = reward_[i] + c_.gamma * next_value * next_non_terminal - value_[i];
      gae = delta + c_.gamma * c_.gae_lambda * next_non_terminal * gae;
      advantage_[i] = gae;
      return_[i] = gae + value_[i];
    }
  }

  void update() {
    const auto n = static_cast<std::size_t>(c_.n_steps);
    const auto m = static_cast<std::size_t>(c_.batch);
    const auto d = static_cast<std::size_t>(dim_);
    const auto na = static_cast<std::size_t>(actions_);
    std::vector<std::size_t> order(n);
    std::vector<float> mb_obs(m * d), logits(m * na), grad_logits(m * na), values(m),
        grad_values(m), pi(na);
    std::vector<float> actor_grad(actor_.params().size()), critic_grad(critic_.params().size());
    std::vector<double> adv(m);
    for (int epoch = 0; epoch < c_.epochs; ++epoch) {
      std::iota(order.begin(), order.end(), std::size_t{0});
      for (std::size_t i = n - 1; i > 0; --i) {  // Fisher-Yates
        const Philox4x32 bits =
            eval::policy_draw(c_.seed, eval::PolicyStream::kPpoShuffle, shuffles_++);
        std::swap(order[i], order[uniform_below(bits.v[0], static_cast<std::uint32_t>(i + 1))]);
      }
      // SB3 drops no data: a short last minibatch is used as is (none with the defaults).
      for (std::size_t start = 0; start < n; start += m) {
        const std::size_t rows = std::min(m, n - start);
        const int r = static_cast<int>(rows);
        for (std::size_t j = 0; j < rows; ++j) {
          std::copy_n(obs_.begin() + static_cast<std::ptrdiff_t>(order[start + j] * d), d,
                      mb_obs.begin() + static_cast<std::ptrdiff_t>(j * d));
          adv[j] = advantage_[order[start + j]];
        }
        normalise(adv, rows);
        actor_.forward(mb_obs.data(), r, logits.data());
        critic_.forward(mb_obs.data(), r, values.data());
        const double scale = 1.0 / static_cast<double>(rows);
        for (std::size_t j = 0; j < rows; ++j) {
          const std::size_t k = order[start + j];
          const float* row_logits = logits.data() + j * na;
          const double ratio = std::exp(log_prob(row_logits, actions_, action_[k]) - logp_[k]);
          const double clipped = std::clamp(ratio, 1.0 - c_.clip, 1.0 + c_.clip);
          const bool unclipped_is_min = ratio * adv[j] <= clipped * adv[j];
          const bool in_range = ratio >= 1.0 - c_.clip && ratio <= 1.0 + c_.clip;
          const double g_logp = (unclipped_is_min || in_range) ? -ratio * adv[j] * scale : 0.0;
          soft_policy(row_logits, actions_, 1.0f, pi.data());
          for (std::size_t a = 0; a < na; ++a) {
            const double indicator = static_cast<int>(a) == action_[k] ? 1.0 : 0.0;
            grad_logits[j * na + a] = static_cast<float>(g_logp * (indicator - pi[a]));
          }
          grad_values[j] = static_cast<float>(
              2.0 * c_.value_coef * (static_cast<double>(values[j]) - return_[k]) * scale);
        }
        actor_.backward(mb_obs.data(), r, grad_logits.data(), actor_grad.data());
        critic_.backward(mb_obs.data(), r, grad_values.data(), critic_grad.data());
        clip_global_norm(actor_grad, critic_grad);
        ++adam_steps_;
        actor_adam_.step(actor_.params(), actor_grad, c_.lr, adam_, adam_steps_);
        critic_adam_.step(critic_.params(), critic_grad, c_.lr, adam_, adam_steps_);
      }
    }
  }

  // (A - mean) / (std + 1e-8) with the unbiased std, as SB3 (torch.std) normalises.
  static void normalise(std::vector<double>& a, std::size_t rows) {
    if (rows < 2) return;
    double mean = 0;
    for (std::size_t j = 0; j < rows; ++j) mean += a[j];
    mean /= static_cast<double>(rows);
    double var = 0;
    for (std::size_t j = 0; j < rows; ++j) var += (a[j] - mean) * (a[j] - mean);
    const double sd = std::sqrt(var / static_cast<double>(rows - 1));
    for (std::size_t j = 0; j < rows; ++j) a[j] = (a[j] - mean) / (sd + 1e-8);
  }

  // torch.nn.utils.clip_grad_norm_ over both networks' parameters together (SB3 has one
  // optimiser for both): scale by max_norm / (norm + 1e-6) when that is below 1.
  void clip_global_norm(std::vector<float>& a, std::vector<float>& b) const {
    double sq = 0;
    for (float g : a) sq += static_cast<double>(g) * g;
    for (float g : b) sq += static_cast<double>(g) * g;
    const double coef = c_.max_grad_norm / (std::sqrt(sq) + 1e-6);
    if (coef >= 1.0) return;
    const auto f = static_cast<float>(coef);
    for (float& g : a) g *= f;
    for (float& g : b) g *= f;
  }

  const PpoConfig& c_;
  std::unique_ptr<Env> env_;
  int dim_;
  int actions_;
  eval::HostMlp actor_, critic_;
  AdamState actor_adam_, critic_adam_;
  AdamConfig adam_;
  long long adam_steps_ = 0;
  std::vector<float> current_;
  std::vector<float> obs_;
  std::vector<int> action_;
  std::vector<double> reward_;
  std::vector<std::uint8_t> episode_start_;
  std::vector<double> value_, logp_, advantage_, return_;
  std::uint64_t draws_ = 0, shuffles_ = 0;
  std::int64_t steps_ = 0, episodes_ = 0;
  double episode_return_ = 0;
  bool last_step_ended_ = false;
  std::deque<double> recent_;
};

}  // namespace

PpoPolicyFile train_ppo(const PpoConfig& config,
                        const std::function<void(const PpoProgress&)>& on_rollout) {
  config.validate();
  PpoRun run(config);
  return run.run(on_rollout);
}

}  // namespace gladius
