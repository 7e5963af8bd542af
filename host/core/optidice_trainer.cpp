// OptiDICE (Lee et al. 2021, arXiv:2106.10783) for discrete actions against the Backend.
//
// The losses (per row in gladius/optidice.hpp), with e(s,a,s') = r + gamma m nu(s') - nu(s),
// soft-chi^2 f and w(y) = (f')^-1(y) = exp(y) for y < 0, y + 1 otherwise:
//   L_nu(nu)   = (1 - gamma) E_{s0}[nu(s0)] + E_D[-alpha f(w(e / alpha)) + w(e / alpha) e]
//                the paper's dual objective in nu after the closed-form inner maximisation
//                w*_nu = max(0, (f')^-1(e_nu / alpha)) (Section 3, Proposition 1), with the
//                single-sample advantage estimate of its practical algorithm (Section 4);
//   L_w(phi)   = E_D[(e - e_phi(s, a))^2], e held constant: the advantage regression whose
//                w_phi = w(e_phi(s, a) / alpha) corrects each (s, a) (the authors' code);
//   L_pi(theta) = -E_D[w_phi(s, a) log pi_theta(a|s)]: weighted behaviour cloning, the
//                paper's policy-extraction option for this setting, w_phi held constant.
// The paper's equation numbers are not given here: its numbered text could not be reached, only
// its abstract. Each term was checked instead against the authors' public implementation
// (github.com/secury/optidice, neural_dice_rl.py): its v_loss, its e_loss of type 'mse', its
// policy_loss of type 'wbc' and its f = 'elu' (the soft-chi^2 above) are these three losses.
// Its optional GenDICE normalisation E_D[w] = 1 is not used.
//
// One iteration: sample B transitions (stream 0) and B episode-start states (stream 1); nu
// forward on [s; s'] and on s0; w and policy forwards on s; the three losses; nu backward over
// both inputs (summed with Backend::add_to), w and policy backwards; Adam on each network.
#include "gladius/optidice_trainer.hpp"

#include "host/core/trainer_support.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace gladius {
namespace {

// The seed streams of trainer_support.hpp: the sampler's and the first network's (here the
// policy, the network that is evaluated) are Off-GLADIUS's; w and nu take the other two.
constexpr std::uint64_t kPolicyInitStream = kFirstNetworkInitStream;
constexpr std::uint64_t kWInitStream = kSecondNetworkInitStream;
constexpr std::uint64_t kNuInitStream = kThirdNetworkInitStream;

enum Counter : int { kIteration = 0, kNuStep = 1, kWStep = 2, kPolicyStep = 3, kNumCounters = 4 };

// One network's parameters, gradients, Adam moments and step sizes for R replicas.
struct Network {
  DeviceArray<float> params, grads, m, v;
  DeviceArray<StepSize> step_size;
};

}  // namespace

void OptiDiceConfig::validate() const {
  common.validate();
  if (!std::isfinite(alpha) || alpha <= 0.0f) {
    throw std::invalid_argument("optidice alpha must be finite and > 0 (got " +
                                std::to_string(alpha) + ")");
  }
}

OptiDiceConfig OptiDiceConfig::paper_defaults(const std::string& env_id) {
  OptiDiceConfig c;
  c.common = OffGladiusConfig::paper_defaults(env_id);  // throws for other environments
  ReplicaConfig& r = c.common.replicas.front();
  c.common.batch = 1024;
  c.alpha = 1.0f;
  r.lambda = 1.0f;
  r.lr_q = 3e-4f;
  r.lr_xi = env_id == "LunarLander-v3" ? 3e-3f : 3e-4f;
  return c;
}

struct OptiDiceTrainer::Buffers {
  DeviceDataset data, initial;
  Network nu, w, policy;
  DeviceArray<float> nu_init_grads;
  DeviceArray<std::uint64_t> sampler_seeds;
  DeviceArray<std::int64_t> counters;
  SampledBatches batches;          // stream 0, from the dataset
  SampledBatches initial_batches;  // stream 1, from the episodes' first transitions
  DeviceArray<float> nu_hidden, nu_out, grad_nu, nu_init_hidden, nu_init_out, grad_nu_init;
  DeviceArray<float> w_hidden, e_out, grad_e, policy_hidden, logits, grad_logits;
  DeviceArray<float> metrics;
};

OptiDiceTrainer::OptiDiceTrainer(Backend& backend, const Dataset& data, OptiDiceConfig config)
    : backend_(backend),
      config_(std::move(config)),
      nu_layout_(MlpSpec{data.obs_dim, config_.common.hidden, 1}),
      w_layout_(MlpSpec{data.obs_dim, config_.common.hidden, data.num_actions}),
      policy_layout_(MlpSpec{data.obs_dim, config_.common.hidden, data.num_actions}),
      num_actions_(data.num_actions),
      buffers_(std::make_unique<Buffers>()) {
  graph_key_ = unique_graph_key("optidice");
  config_.validate();
  const OffGladiusConfig& c = config_.common;
  const int R = replicas();
  const std::size_t B = static_cast<std::size_t>(c.batch);
  const std::size_t A = static_cast<std::size_t>(num_actions_);
  const std::size_t n = static_cast<std::size_t>(data.size());
  Buffers& b = *buffers_;

  b.data = upload_training_dataset(backend_, data);
  std::vector<std::size_t> starts;  // the first transition of every episode
  for (std::size_t i = 0; i < n; ++i) {
    if (i == 0 || data.terminated[i - 1] != 0 || data.truncated[i - 1] != 0) starts.push_back(i);
  }
  b.initial = upload_dataset_rows(backend_, data, starts);

  auto make_network = [&](const MlpLayout& layout, std::uint64_t stream, bool w_rate) {
    Network net;
    const std::size_t total = layout.stride() * static_cast<std::size_t>(R);
    net.params = backend_.allocate_array<float>(total);
    net.grads = backend_.allocate_array<float>(total);
    net.m = backend_.allocate_array<float>(total);
    net.v = backend_.allocate_array<float>(total);
    net.step_size = backend_.allocate_array<StepSize>(static_cast<std::size_t>(R));
    std::vector<float> init(total);
    std::vector<StepSize> lr(static_cast<std::size_t>(R));
    for (int r = 0; r < R; ++r) {
      const ReplicaConfig& rc = c.replicas[static_cast<std::size_t>(r)];
      orthogonal_init(layout, derive_seed(rc.seed, stream), c.init_gain,
                      init.data() + static_cast<std::size_t>(r) * layout.stride());
      lr[static_cast<std::size_t>(r)] = StepSize{w_rate ? rc.lr_xi : rc.lr_q, 0.0f, 0, 0};
    }
    upload(backend_, net.params, init);
    upload(backend_, net.step_size, lr);
    return net;
  };
  b.nu = make_network(nu_layout_, kNuInitStream, false);
  b.w = make_network(w_layout_, kWInitStream, true);
  b.policy = make_network(policy_layout_, kPolicyInitStream, false);
  b.nu_init_grads =
      backend_.allocate_array<float>(nu_layout_.stride() * static_cast<std::size_t>(R));
  b.sampler_seeds = upload_sampler_seeds(backend_, c.replicas);
  b.counters = backend_.allocate_array<std::int64_t>(kNumCounters);

  const std::size_t rows = static_cast<std::size_t>(R) * B;
  b.batches = SampledBatches(backend_, R, c.batch, data.obs_dim);
  b.initial_batches = SampledBatches(backend_, R, c.batch, data.obs_dim);
  auto hidden = [&](const MlpLayout& layout, std::size_t r) {
    return backend_.allocate_array<float>(std::max<std::size_t>(1, r * layout.hidden_total()));
  };
  b.nu_hidden = hidden(nu_layout_, 2 * rows);
  b.nu_out = backend_.allocate_array<float>(2 * rows);
  b.grad_nu = backend_.allocate_array<float>(2 * rows);
  b.nu_init_hidden = hidden(nu_layout_, rows);
  b.nu_init_out = backend_.allocate_array<float>(rows);
  b.grad_nu_init = backend_.allocate_array<float>(rows);
  b.w_hidden = hidden(w_layout_, rows);
  b.e_out = backend_.allocate_array<float>(rows * A);
  b.grad_e = backend_.allocate_array<float>(rows * A);
  b.policy_hidden = hidden(policy_layout_, rows);
  b.logits = backend_.allocate_array<float>(rows * A);
  b.grad_logits = backend_.allocate_array<float>(rows * A);
  b.metrics = backend_.allocate_array<float>(static_cast<std::size_t>(R) * kNumMetrics);
  backend_.synchronize();
}

OptiDiceTrainer::~OptiDiceTrainer() = default;

void OptiDiceTrainer::iteration_body() {
  Buffers& b = *buffers_;
  const OffGladiusConfig& c = config_.common;
  const int R = replicas(), B = c.batch;
  const std::size_t pair_stride = b.batches.pair_stride;
  const std::int64_t* iteration = b.counters.data() + kIteration;
  b.batches.sample(backend_, b.data.view, b.sampler_seeds.data(), iteration, 0);
  b.initial_batches.sample(backend_, b.initial.view, b.sampler_seeds.data(), iteration, 1);
  const float* obs = b.batches.obs(0);
  const float* init_obs = b.initial_batches.obs(0);
  backend_.mlp_forward(nu_layout_, R, 2 * B, b.nu.params.data(), obs, pair_stride,
                       b.nu_hidden.data(), b.nu_out.data());
  backend_.mlp_forward(nu_layout_, R, B, b.nu.params.data(), init_obs, pair_stride,
                       b.nu_init_hidden.data(), b.nu_init_out.data());
  backend_.mlp_forward(w_layout_, R, B, b.w.params.data(), obs, pair_stride, b.w_hidden.data(),
                       b.e_out.data());
  backend_.mlp_forward(policy_layout_, R, B, b.policy.params.data(), obs, pair_stride,
                       b.policy_hidden.data(), b.logits.data());
  OptiDiceArgs loss;
  loss.replicas = R;
  loss.batch = B;
  loss.actions = num_actions_;
  loss.gamma = c.gamma;
  loss.alpha = config_.alpha;
  loss.nu = b.nu_out.data();
  loss.nu_init = b.nu_init_out.data();
  loss.e = b.e_out.data();
  loss.logits = b.logits.data();
  loss.action = b.batches.actions(0);
  loss.reward = b.batches.rewards(0);
  loss.mask = b.batches.masks(0);
  loss.grad_nu = b.grad_nu.data();
  loss.grad_nu_init = b.grad_nu_init.data();
  loss.grad_e = b.grad_e.data();
  loss.grad_logits = b.grad_logits.data();
  loss.metrics = b.metrics.data();
  backend_.optidice_loss(loss);

  backend_.mlp_backward(nu_layout_, R, 2 * B, b.nu.params.data(), obs, pair_stride,
                        b.nu_hidden.data(), b.grad_nu.data(), b.nu.grads.data(), nullptr);
  backend_.mlp_backward(nu_layout_, R, B, b.nu.params.data(), init_obs, pair_stride,
                        b.nu_init_hidden.data(), b.grad_nu_init.data(), b.nu_init_grads.data(),
                        nullptr);
  backend_.add_to(b.nu.grads.data(), b.nu_init_grads.data(), b.nu.grads.size());
  backend_.mlp_backward(w_layout_, R, B, b.w.params.data(), obs, pair_stride, b.w_hidden.data(),
                        b.grad_e.data(), b.w.grads.data(), nullptr);
  backend_.mlp_backward(policy_layout_, R, B, b.policy.params.data(), obs, pair_stride,
                        b.policy_hidden.data(), b.grad_logits.data(), b.policy.grads.data(),
                        nullptr);
  auto adam = [&](const MlpLayout& layout, Network& net, Counter step) {
    backend_.adam_step(AdamArgs{R, layout.stride(), net.params.data(), net.grads.data(),
                                net.m.data(), net.v.data(), net.step_size.data(), c.adam,
                                b.counters.data() + step, iteration});
  };
  adam(nu_layout_, b.nu, kNuStep);
  adam(w_layout_, b.w, kWStep);
  adam(policy_layout_, b.policy, kPolicyStep);
  backend_.increment(b.counters.data() + kIteration);
}

void OptiDiceTrainer::train(std::int64_t n) {
  if (n <= 0) return;
  backend_.repeat(
      graph_key_, [this] { iteration_body(); }, n);
  iteration_ += n;
}

TrainingMetrics OptiDiceTrainer::read_metrics() {
  return read_and_reset_metrics(backend_, buffers_->metrics.data(), replicas(), iteration_);
}

std::vector<float> OptiDiceTrainer::q_params() const {
  const Buffers& b = *buffers_;
  return download(backend_, b.policy.params.data(),
                  policy_layout_.stride() * static_cast<std::size_t>(replicas()));
}

ReplicaState OptiDiceTrainer::state(int replica) const {
  if (replica < 0 || replica >= replicas()) throw std::out_of_range("replica index");
  const Buffers& b = *buffers_;
  const std::size_t ps = policy_layout_.stride(), po = static_cast<std::size_t>(replica) * ps;
  const std::size_t ns = nu_layout_.stride(), no = static_cast<std::size_t>(replica) * ns;
  ReplicaState s;
  s.q_params = download(backend_, b.policy.params.data() + po, ps);
  s.q_adam_m = download(backend_, b.policy.m.data() + po, ps);
  s.q_adam_v = download(backend_, b.policy.v.data() + po, ps);
  s.xi_params = download(backend_, b.nu.params.data() + no, ns);
  s.xi_adam_m = download(backend_, b.nu.m.data() + no, ns);
  s.xi_adam_v = download(backend_, b.nu.v.data() + no, ns);
  return s;
}

std::vector<float> OptiDiceTrainer::evaluate_q(int replica, const std::vector<float>& obs,
                                               int rows) const {
  if (replica < 0 || replica >= replicas()) throw std::out_of_range("replica index");
  const std::size_t d = static_cast<std::size_t>(policy_layout_.spec().input_dim);
  if (rows <= 0 || obs.size() != static_cast<std::size_t>(rows) * d) {
    throw std::invalid_argument("evaluate_q: expected rows x " + std::to_string(d) +
                                " observation values");
  }
  return evaluate_mlp(
      backend_, policy_layout_,
      buffers_->policy.params.data() + static_cast<std::size_t>(replica) * policy_layout_.stride(),
      obs, rows);
}

Checkpoint make_checkpoint(const OptiDiceTrainer& trainer) {
  Checkpoint c;
  c.algo = "optidice";
  c.algo_settings = nlohmann::json{
      {"alpha", trainer.config().alpha},
      {"q_network", "policy logits"},
      {"xi_network",
       "nu"}}.dump();
  c.q_spec = trainer.q_layout().spec();
  c.xi_spec = trainer.nu_layout().spec();
  c.config = trainer.config().common;
  c.iteration = trainer.iteration();
  for (int r = 0; r < trainer.replicas(); ++r) c.replicas.push_back(trainer.state(r));
  return c;
}

}  // namespace gladius
