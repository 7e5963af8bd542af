// Off-GLADIUS (paper Algorithm 1, docs/DESIGN.md section 1) against the Backend. One iteration:
//   xi_steps times: sample B2; Q forward on s' (frozen); xi forward on s; D and dD/dxi; xi
//                   backward (one Backend::ascent_gradient); Adam on xi
//   once:           sample B1; Q forward on [s; s']; xi forward on s (frozen); L and dL/dQ;
//                   Q backward over [s; s'] (full residual gradient); Adam on Q
// Q does not change during the xi steps, so the iteration draws all xi_steps + 1 batches (Philox
// streams 0 .. xi_steps) in one launch and runs Q on the s' rows of every xi-step batch in one
// forward, before the first xi step: the same numbers as step-by-step, in far fewer launches.
// Everything stays on the backend; the iteration counter lives there too, so the CUDA backend
// replays the captured iteration without host work.
#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "gladius/off_gladius_trainer.hpp"
#include "gladius/return_to_go.hpp"

#include "host/core/trainer_support.hpp"

namespace gladius {
namespace {

enum Counter : int { kIteration = 0, kQStep = 1, kXiStep = 2, kBehaviorStep = 3 };

// The behaviour network's Adam step: constant, the rate at which its cross-entropy settles within
// a few thousand iterations on the paper's datasets (docs/REPRODUCTION.md section 2.7).
constexpr float kBehaviorLearningRate = 1e-3f;

bool filters_actions(const OffGladiusConfig& config) {
  return std::any_of(config.replicas.begin(), config.replicas.end(),
                     [](const ReplicaConfig& r) { return r.support_filter > 0.0f; });
}

}  // namespace

struct OffGladiusTrainer::Buffers {
  DeviceDataset data;  // resident on the backend
  // With mc_warm_start: the dataset's discounted return-to-go, and the view of `data` whose
  // rewards are it (what the warm-start iterations sample).
  DeviceArray<float> return_to_go;
  DatasetView warm_view;
  // Per-replica settings.
  DeviceArray<float> lambda;
  DeviceArray<DescentShape> descent_shape;
  DeviceArray<std::uint64_t> sampler_seeds;
  // The iteration's xi_steps + 1 batches (streams 0 .. xi_steps) and their activations.
  SampledBatches batches;
  DeviceArray<float> q_next_hidden, q_next;  // Q on the s' rows of every xi-step batch
  DeviceArray<float> q_hidden, q_out, grad_q;
  DeviceArray<float> xi_hidden, xi_out, grad_xi;
  // The behaviour network's activations, logits and their gradient on the descent batch's s,
  // and its cross-entropy summed over the iterations since the last read.
  DeviceArray<float> behavior_hidden, behavior_logits, grad_behavior, behavior_loss;
  std::int64_t behavior_loss_since = 0;  // the iteration at which behavior_loss was last read
};

OffGladiusTrainer::OffGladiusTrainer(Backend& backend, const Dataset& data, OffGladiusConfig config)
    : Trainer(backend, Algo::kOffGladius, static_cast<int>(config.replicas.size()),
              filters_actions(config) ? kBehaviorStep + 1 : kBehaviorStep),
      config_(std::move(config)),
      num_actions_(data.num_actions),
      q_(backend, "q", MlpSpec{data.obs_dim, config_.hidden, data.num_actions, config_.layer_norm},
         replicas(), kQStep),
      xi_(backend, "xi",
          MlpSpec{data.obs_dim, config_.hidden, data.num_actions, config_.layer_norm}, replicas(),
          kXiStep),
      buffers_(std::make_unique<Buffers>()) {
  config_.validate();
  if (config_.layer_norm && backend.kind() == BackendKind::kCuda) {
    throw std::invalid_argument(
        "layer_norm runs on the CPU backend only for now; train with --backend cpu, or without "
        "--layer-norm");
  }
  const bool averages = std::any_of(config_.replicas.begin(), config_.replicas.end(),
                                    [](const ReplicaConfig& r) { return r.average_q; });
  if (averages) {
    q_average_ = std::make_unique<Network>(backend, "q_average", q_.layout.spec(), replicas(), -1);
    q_sum_ = std::make_unique<Network>(backend, "q_sum", q_.layout.spec(), replicas(), -1);
    register_network(*q_average_);
  }
  register_network(q_);
  register_network(xi_);
  if (averages) register_network(*q_sum_);
  if (filters_actions(config_)) {
    behavior_ = std::make_unique<Network>(backend, "behavior",
                                          MlpSpec{data.obs_dim, config_.hidden, data.num_actions},
                                          replicas(), kBehaviorStep);
    register_network(*behavior_);
  }
  Buffers& b = *buffers_;
  b.data = upload_training_dataset(backend_, data);
  if (config_.mc_warm_start > 0) {
    const std::vector<float> g = discounted_return_to_go(data, config_.gamma);
    b.return_to_go = backend_.allocate_array<float>(g.size());
    upload(backend_, b.return_to_go, g);
    b.warm_view = b.data.view;
    b.warm_view.reward = b.return_to_go.data();
  }
  const int R = replicas();
  const std::size_t B = static_cast<std::size_t>(config_.batch);
  const std::size_t A = static_cast<std::size_t>(num_actions_);

  std::vector<std::uint64_t> q_seeds(R), xi_seeds(R);
  std::vector<float> lambda(R), bias(R);
  std::vector<StepSize> q_lr(R), xi_lr(R);
  std::vector<DescentShape> shape(R);
  const float reward_level = mean_reward_level(data, config_.gamma);
  for (int r = 0; r < R; ++r) {
    const ReplicaConfig& rc = config_.replicas[r];
    q_seeds[r] = derive_seed(rc.seed, kFirstNetworkInitStream);
    xi_seeds[r] = derive_seed(rc.seed, kSecondNetworkInitStream);
    bias[r] = rc.init_bias_from_data ? reward_level : rc.init_bias;
    q_lr[r] = replica_step_size(config_, rc, rc.lr_q);
    xi_lr[r] = replica_step_size(config_, rc, rc.lr_xi);
    lambda[r] = rc.lambda;
    shape[r] = rc.descent_shape();
  }
  q_.initialise(backend_, q_seeds, config_.init_gain, q_lr, bias);
  xi_.initialise(backend_, xi_seeds, config_.init_gain, xi_lr, bias);
  // Until its first window closes, a replica acts with its initial Q; the sum starts at zero.
  if (q_average_) {
    backend_.copy_device(q_average_->params.data(), q_.params.data(), q_.total() * sizeof(float));
  }
  b.lambda = backend_.allocate_array<float>(R);
  b.sampler_seeds = upload_sampler_seeds(backend_, config_.replicas);
  upload(backend_, b.lambda, lambda);
  b.descent_shape = backend_.allocate_array<DescentShape>(R);
  upload(backend_, b.descent_shape, shape);

  const std::size_t K = static_cast<std::size_t>(config_.xi_steps);
  const MlpLayout& q_layout = q_.layout;
  b.batches = SampledBatches(backend_, R, config_.batch, data.obs_dim, config_.xi_steps + 1);
  if (K > 0) {
    b.q_next_hidden = backend_.allocate_array<float>(
        std::max<std::size_t>(1, R * K * B * q_layout.hidden_total()));
    b.q_next = backend_.allocate_array<float>(R * K * B * A);
  }
  b.q_hidden = backend_.allocate_array<float>(R * 2 * B * q_layout.hidden_total());
  b.q_out = backend_.allocate_array<float>(R * 2 * B * A);
  b.grad_q = backend_.allocate_array<float>(R * 2 * B * A);
  b.xi_hidden = backend_.allocate_array<float>(R * B * xi_.layout.hidden_total());
  b.xi_out = backend_.allocate_array<float>(R * B * A);
  b.grad_xi = backend_.allocate_array<float>(R * B * A);
  if (behavior_) {
    std::vector<std::uint64_t> seeds(R);
    std::vector<StepSize> lr(R);
    for (int r = 0; r < R; ++r) {
      seeds[r] = derive_seed(config_.replicas[r].seed, kBehaviorNetworkInitStream);
      lr[r].c1 = kBehaviorLearningRate;
    }
    behavior_->initialise(backend_, seeds, config_.init_gain, lr);
    b.behavior_hidden = backend_.allocate_array<float>(R * B * behavior_->layout.hidden_total());
    b.behavior_logits = backend_.allocate_array<float>(R * B * A);
    b.grad_behavior = backend_.allocate_array<float>(R * B * A);
    b.behavior_loss = backend_.allocate_array<float>(R);
  }
  backend_.synchronize();
}

OffGladiusTrainer::~OffGladiusTrainer() = default;

void OffGladiusTrainer::sample_batches() {
  Buffers& b = *buffers_;
  b.batches.sample(backend_, warm_phase_ ? b.warm_view : b.data.view, b.sampler_seeds.data(),
                   iteration_counter(), 0);
  // Q is frozen during the xi steps: V(s') of all of them needs one forward, on the s' rows of
  // streams 0 .. xi_steps - 1, which follow one another (SampleArgs layout).
  const int K = config_.xi_steps, B = config_.batch;
  if (K == 0) return;
  backend_.mlp_forward(q_.layout, replicas(), K * B, q_.params.data(), b.batches.next_obs(0),
                       b.batches.pair_stride, b.q_next_hidden.data(), b.q_next.data());
}

void OffGladiusTrainer::ascent_step(int k) {
  Buffers& b = *buffers_;
  const int R = replicas(), B = config_.batch;
  const std::size_t rows = static_cast<std::size_t>(B), pair_stride = b.batches.pair_stride;
  const float* s = b.batches.obs(k);
  AscentArgs ascent;
  ascent.replicas = R;
  ascent.batch = B;
  ascent.actions = num_actions_;
  ascent.lambda = b.lambda.data();
  ascent.q_next = b.q_next.data() + k * rows * num_actions_;
  ascent.q_next_replica_stride = static_cast<std::size_t>(config_.xi_steps) * rows * num_actions_;
  ascent.xi = b.xi_out.data();
  ascent.action = b.batches.actions(k);
  ascent.mask = b.batches.masks(k);
  ascent.grad_xi = b.grad_xi.data();
  ascent.metrics = metrics();
  backend_.ascent_gradient(xi_.layout, xi_.params.data(), s, pair_stride, b.xi_hidden.data(),
                           b.xi_out.data(), ascent, xi_.grads.data());
  xi_.adam_step(backend_, config_.adam, counters());
}

void OffGladiusTrainer::descent_step() {
  Buffers& b = *buffers_;
  const int R = replicas(), B = config_.batch, K = config_.xi_steps;
  const std::size_t pair_stride = b.batches.pair_stride;
  // The last stream's [s; s'] rows are contiguous (SampleArgs layout).
  const float* pair = b.batches.obs(K);
  backend_.mlp_forward(q_.layout, R, 2 * B, q_.params.data(), pair, pair_stride, b.q_hidden.data(),
                       b.q_out.data());
  // xi is frozen here.
  backend_.mlp_forward(xi_.layout, R, B, xi_.params.data(), pair, pair_stride, b.xi_hidden.data(),
                       b.xi_out.data());
  DescentArgs descent;
  descent.replicas = R;
  descent.batch = B;
  descent.actions = num_actions_;
  // The warm start's target is the sampled return-to-go alone: with gamma 0 the row loss is
  // rho(G - Q(s)[a]), the bias correction (gamma^2 times) vanishes and so does every gradient
  // through Q(s').
  descent.gamma = warm_phase_ ? 0.0f : config_.gamma;
  descent.lambda = b.lambda.data();
  descent.shape = b.descent_shape.data();
  descent.q = b.q_out.data();
  descent.xi = b.xi_out.data();
  descent.action = b.batches.actions(K);
  descent.reward = b.batches.rewards(K);
  descent.mask = b.batches.masks(K);
  descent.grad_q = b.grad_q.data();
  descent.metrics = metrics();
  backend_.soft_bellman_descent(descent);
  backend_.mlp_backward(q_.layout, R, 2 * B, q_.params.data(), pair, pair_stride, b.q_hidden.data(),
                        b.grad_q.data(), q_.grads.data(), nullptr);
  q_.adam_step(backend_, config_.adam, counters());
}

void OffGladiusTrainer::behavior_step() {
  Buffers& b = *buffers_;
  const int R = replicas(), B = config_.batch, K = config_.xi_steps;
  const float* s = b.batches.obs(K);  // the descent batch's s rows
  const MlpLayout& layout = behavior_->layout;
  backend_.mlp_forward(layout, R, B, behavior_->params.data(), s, b.batches.pair_stride,
                       b.behavior_hidden.data(), b.behavior_logits.data());
  BehaviorCloningArgs loss;
  loss.replicas = R;
  loss.batch = B;
  loss.actions = num_actions_;
  loss.logits = b.behavior_logits.data();
  loss.action = b.batches.actions(K);
  loss.grad_logits = b.grad_behavior.data();
  loss.loss_sum = b.behavior_loss.data();
  backend_.behavior_cloning_loss(loss);
  backend_.mlp_backward(layout, R, B, behavior_->params.data(), s, b.batches.pair_stride,
                        b.behavior_hidden.data(), b.grad_behavior.data(), behavior_->grads.data(),
                        nullptr);
  behavior_->adam_step(backend_, config_.adam, counters());
}

void OffGladiusTrainer::iteration_body() {
  sample_batches();
  for (int k = 0; k < config_.xi_steps; ++k) ascent_step(k);
  descent_step();
  if (behavior_) behavior_step();
  if (q_sum_) backend_.add_to(q_sum_->params.data(), q_.params.data(), q_.total());
  backend_.increment(iteration_counter());
}

void OffGladiusTrainer::train(std::int64_t n) {
  if (n <= 0) return;
  // The warm start is the iterations before mc_warm_start, counted from the run's start, so a
  // run resumed inside it finishes it where an uninterrupted one does.
  const std::int64_t warm =
      std::min(n, std::max<std::int64_t>(0, config_.mc_warm_start - iteration()));
  if (warm > 0) {
    // Cleared however the iterations end, so a trainer whose warm phase threw (a diverging
    // run, a backend error) never runs its later iterations as warm-start ones.
    struct WarmPhase {
      bool& flag;
      explicit WarmPhase(bool& f) : flag(f) { flag = true; }
      ~WarmPhase() { flag = false; }
      WarmPhase(const WarmPhase&) = delete;
      WarmPhase& operator=(const WarmPhase&) = delete;
    } phase(warm_phase_);
    run_iterations(warm, "mc_warm_start");
  }
  run_iterations(n - warm, {});
}

void OffGladiusTrainer::run_iterations(std::int64_t n, std::string_view phase) {
  if (n <= 0) return;
  if (!q_sum_) {
    repeat_iterations(n, phase);
    return;
  }
  // The windows are aligned to multiples of average_window, so a resumed run (whose sum the
  // checkpoint holds) closes them where an uninterrupted one does.
  repeat_in_periods(
      n, config_.average_window, [this] { close_average_window(); }, phase);
  const std::size_t stride = q_.stride();
  for (int r = 0; r < replicas(); ++r) {
    if (config_.replicas[r].average_q) continue;
    backend_.copy_device(q_average_->replica_params(r), q_.replica_params(r),
                         stride * sizeof(float));
  }
}

void OffGladiusTrainer::close_average_window() {
  // Every replica's mean in one upload: the replicas that do not average get their Q back in
  // q_average before train() returns, so their mean here is never read.
  std::vector<float> mean = download(backend_, q_sum_->params.data(), q_sum_->total());
  const double window = static_cast<double>(config_.average_window);
  for (float& v : mean) v = static_cast<float>(v / window);
  upload(backend_, q_average_->params, mean);
  backend_.synchronize();  // the copy may be asynchronous and `mean` ends here
  backend_.fill_zero(q_sum_->params.data(), q_sum_->total() * sizeof(float));
}

void OffGladiusTrainer::restore_state(const TrainerState& state) {
  Trainer::restore_state(state);
  if (!behavior_) return;
  backend_.fill_zero(buffers_->behavior_loss.data(),
                     buffers_->behavior_loss.size() * sizeof(float));
  buffers_->behavior_loss_since = iteration();
}

std::optional<ProbeDiagnostics> OffGladiusTrainer::probe(const std::vector<float>& probe_obs,
                                                         int rows) const {
  const int R = replicas();
  const MlpLayout& q_layout = q_.layout;
  const std::size_t d = static_cast<std::size_t>(q_layout.spec().input_dim);
  if (rows <= 0 || probe_obs.size() != static_cast<std::size_t>(rows) * d) {
    throw std::invalid_argument("probe: expected rows x " + std::to_string(d) +
                                " observation values");
  }
  ProbeDiagnostics p;
  auto norms = [&](const float* grads, std::size_t stride, std::vector<double>& out) {
    const std::vector<float> g = download(backend_, grads, stride * R);
    for (int r = 0; r < R; ++r) {
      double sum = 0;
      for (std::size_t i = 0; i < stride; ++i) sum += double(g[r * stride + i]) * g[r * stride + i];
      out.push_back(std::sqrt(sum));
    }
  };
  norms(q_.grads.data(), q_.stride(), p.q_grad_norm);
  norms(xi_.grads.data(), xi_.stride(), p.xi_grad_norm);

  // Every replica's Q on the same probe rows (input replica stride 0).
  const std::size_t n = static_cast<std::size_t>(rows), A = static_cast<std::size_t>(num_actions_);
  auto input = backend_.allocate_array<float>(probe_obs.size());
  auto hidden =
      backend_.allocate_array<float>(std::max<std::size_t>(1, R * n * q_layout.hidden_total()));
  auto output = backend_.allocate_array<float>(R * n * A);
  upload(backend_, input, probe_obs);
  backend_.mlp_forward(q_layout, R, rows, q_.params.data(), input.data(), 0, hidden.data(),
                       output.data());
  const std::vector<float> q = download(backend_, output.data(), output.size());
  for (int r = 0; r < R; ++r) {
    std::vector<double> share(A, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      const float* row = q.data() + (r * n + i) * A;
      share[static_cast<std::size_t>(std::max_element(row, row + A) - row)] += 1.0 / double(n);
    }
    p.greedy_share.push_back(std::move(share));
  }
  if (behavior_) {
    // The cross-entropy sums since the last probe become means, and start again.
    Buffers& b = *buffers_;
    const std::vector<float> sums = download(backend_, b.behavior_loss.data(), R);
    const double steps =
        static_cast<double>(std::max<std::int64_t>(1, iteration() - b.behavior_loss_since));
    for (float s : sums) p.behavior_loss.push_back(s / steps);
    backend_.fill_zero(b.behavior_loss.data(), R * sizeof(float));
    b.behavior_loss_since = iteration();
  }
  return p;
}

}  // namespace gladius
