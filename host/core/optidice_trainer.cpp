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

}  // namespace

void OptiDiceConfig::validate() const {
  common.validate();
  common.refuse_off_gladius_options("optidice");
  if (!std::isfinite(alpha) || alpha <= 0.0f) {
    throw std::invalid_argument("optidice alpha must be finite and > 0 (got " +
                                std::to_string(alpha) + ")");
  }
}

OptiDiceConfig OptiDiceConfig::paper_defaults(const std::string& env_id) {
  OptiDiceConfig c;
  // The shared part of Off-GLADIUS's defaults (throws for other environments): one
  // architecture and run length for every algorithm.
  c.common = OffGladiusConfig::paper_defaults(env_id);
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
  DeviceArray<float> nu_init_grads;
  DeviceArray<std::uint64_t> sampler_seeds;
  SampledBatches batches;          // stream 0, from the dataset
  SampledBatches initial_batches;  // stream 1, from the episodes' first transitions
  DeviceArray<float> nu_hidden, nu_out, grad_nu, nu_init_hidden, nu_init_out, grad_nu_init;
  DeviceArray<float> w_hidden, e_out, grad_e, policy_hidden, logits, grad_logits;
};

OptiDiceTrainer::OptiDiceTrainer(Backend& backend, const Dataset& data, OptiDiceConfig config)
    : Trainer(backend, Algo::kOptiDice, static_cast<int>(config.common.replicas.size()),
              kNumCounters),
      config_(std::move(config)),
      num_actions_(data.num_actions),
      policy_(backend, "policy", MlpSpec{data.obs_dim, config_.common.hidden, data.num_actions},
              replicas(), kPolicyStep),
      nu_(backend, "nu", MlpSpec{data.obs_dim, config_.common.hidden, 1}, replicas(), kNuStep),
      w_(backend, "w", MlpSpec{data.obs_dim, config_.common.hidden, data.num_actions}, replicas(),
         kWStep),
      buffers_(std::make_unique<Buffers>()) {
  config_.validate();
  // The policy first: it is the acting network (gladius/trainer.hpp).
  register_network(policy_);
  register_network(nu_);
  register_network(w_);
  const TrainerConfig& c = config_.common;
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

  auto initialise = [&](Network& net, std::uint64_t stream, bool w_rate) {
    std::vector<std::uint64_t> seeds(static_cast<std::size_t>(R));
    std::vector<StepSize> lr(static_cast<std::size_t>(R));
    for (int r = 0; r < R; ++r) {
      const ReplicaConfig& rc = c.replicas[static_cast<std::size_t>(r)];
      seeds[static_cast<std::size_t>(r)] = derive_seed(rc.seed, stream);
      lr[static_cast<std::size_t>(r)] = StepSize{w_rate ? rc.lr_xi : rc.lr_q, 0.0f, 0, 0};
    }
    net.initialise(backend_, seeds, c.init_gain, lr);
  };
  initialise(nu_, kNuInitStream, false);
  initialise(w_, kWInitStream, true);
  initialise(policy_, kPolicyInitStream, false);
  b.nu_init_grads = backend_.allocate_array<float>(nu_.total());
  b.sampler_seeds = upload_sampler_seeds(backend_, c.replicas);

  const std::size_t rows = static_cast<std::size_t>(R) * B;
  b.batches = SampledBatches(backend_, R, c.batch, data.obs_dim);
  b.initial_batches = SampledBatches(backend_, R, c.batch, data.obs_dim);
  auto hidden = [&](const MlpLayout& layout, std::size_t r) {
    return backend_.allocate_array<float>(std::max<std::size_t>(1, r * layout.hidden_total()));
  };
  b.nu_hidden = hidden(nu_.layout, 2 * rows);
  b.nu_out = backend_.allocate_array<float>(2 * rows);
  b.grad_nu = backend_.allocate_array<float>(2 * rows);
  b.nu_init_hidden = hidden(nu_.layout, rows);
  b.nu_init_out = backend_.allocate_array<float>(rows);
  b.grad_nu_init = backend_.allocate_array<float>(rows);
  b.w_hidden = hidden(w_.layout, rows);
  b.e_out = backend_.allocate_array<float>(rows * A);
  b.grad_e = backend_.allocate_array<float>(rows * A);
  b.policy_hidden = hidden(policy_.layout, rows);
  b.logits = backend_.allocate_array<float>(rows * A);
  b.grad_logits = backend_.allocate_array<float>(rows * A);
  backend_.synchronize();
}

OptiDiceTrainer::~OptiDiceTrainer() = default;

void OptiDiceTrainer::iteration_body() {
  Buffers& b = *buffers_;
  const TrainerConfig& c = config_.common;
  const int R = replicas(), B = c.batch;
  const std::size_t pair_stride = b.batches.pair_stride;
  const std::int64_t* iteration = iteration_counter();
  b.batches.sample(backend_, b.data.view, b.sampler_seeds.data(), iteration, 0);
  b.initial_batches.sample(backend_, b.initial.view, b.sampler_seeds.data(), iteration, 1);
  const float* obs = b.batches.obs(0);
  const float* init_obs = b.initial_batches.obs(0);
  backend_.mlp_forward(nu_.layout, R, 2 * B, nu_.params.data(), obs, pair_stride,
                       b.nu_hidden.data(), b.nu_out.data());
  backend_.mlp_forward(nu_.layout, R, B, nu_.params.data(), init_obs, pair_stride,
                       b.nu_init_hidden.data(), b.nu_init_out.data());
  backend_.mlp_forward(w_.layout, R, B, w_.params.data(), obs, pair_stride, b.w_hidden.data(),
                       b.e_out.data());
  backend_.mlp_forward(policy_.layout, R, B, policy_.params.data(), obs, pair_stride,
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
  loss.metrics = metrics();
  backend_.optidice_loss(loss);

  backend_.mlp_backward(nu_.layout, R, 2 * B, nu_.params.data(), obs, pair_stride,
                        b.nu_hidden.data(), b.grad_nu.data(), nu_.grads.data(), nullptr);
  backend_.mlp_backward(nu_.layout, R, B, nu_.params.data(), init_obs, pair_stride,
                        b.nu_init_hidden.data(), b.grad_nu_init.data(), b.nu_init_grads.data(),
                        nullptr);
  backend_.add_to(nu_.grads.data(), b.nu_init_grads.data(), nu_.grads.size());
  backend_.mlp_backward(w_.layout, R, B, w_.params.data(), obs, pair_stride, b.w_hidden.data(),
                        b.grad_e.data(), w_.grads.data(), nullptr);
  backend_.mlp_backward(policy_.layout, R, B, policy_.params.data(), obs, pair_stride,
                        b.policy_hidden.data(), b.grad_logits.data(), policy_.grads.data(),
                        nullptr);
  nu_.adam_step(backend_, c.adam, counters());
  w_.adam_step(backend_, c.adam, counters());
  policy_.adam_step(backend_, c.adam, counters());
  backend_.increment(iteration_counter());
}

}  // namespace gladius
