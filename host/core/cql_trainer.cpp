// Discrete CQL against the Backend. One iteration (one gradient step):
//   sample B; Q forward on s (kept for the backward) and on s'; target forward on s';
//   CQL loss and dL/dQ(s); Q backward over s; Adam on Q
// The loss (gladius/cql.hpp): Huber TD error to the double-DQN target
// r + gamma m Q_target(s', argmax_a Q(s', a)) plus alpha (logsumexp_a Q(s, a) - Q(s, a_data)).
//
// Target network: a hard copy every target_update_every iterations. train() splits its run
// into repeat() chunks that end on those iterations and enqueues Backend::copy_device between
// chunks: the copy is stream-ordered (no host wait), and the captured iteration stays one
// graph replayed any number of times, so no device-side conditional is needed.
//
// Defaults (CqlConfig::paper_defaults). d3rlpy's DiscreteCQL uses Adam lr 6.25e-5, batch 32,
// alpha 1, gamma 0.99, a hard target update every 8000 steps; we keep gamma and the target
// period but take batch, lr and alpha from the values the Off-GLADIUS paper reports for its
// CQL baseline, so that the comparison runs CQL as the paper did: batch 1024, lr 3e-4 on
// CartPole and Acrobot and 1e-3 on LunarLander, alpha 5 on CartPole and 1 elsewhere. The
// networks and iteration counts are Off-GLADIUS's, so all algorithms share one architecture.
#include "gladius/cql_trainer.hpp"

#include "host/core/trainer_support.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace gladius {
namespace {

// The seed streams are Off-GLADIUS's (trainer_support.hpp): a CQL replica with seed s starts
// from the same Q as an Off-GLADIUS replica with seed s, and samples the same batches.
enum Counter : int { kIteration = 0, kQStep = 1, kNumCounters = 2 };

}  // namespace

void CqlConfig::validate() const {
  common.validate();
  common.refuse_off_gladius_options("cql");
  if (!std::isfinite(alpha) || alpha < 0.0f) {
    throw std::invalid_argument("cql alpha must be finite and >= 0 (got " + std::to_string(alpha) +
                                ")");
  }
  if (target_update_every < 1) {
    throw std::invalid_argument("cql target_update_every must be at least 1 (got " +
                                std::to_string(target_update_every) + ")");
  }
}

CqlConfig CqlConfig::paper_defaults(const std::string& env_id) {
  CqlConfig c;
  // The shared part of Off-GLADIUS's defaults (throws for other environments): one
  // architecture and run length for every algorithm.
  c.common = OffGladiusConfig::paper_defaults(env_id);
  ReplicaConfig& r = c.common.replicas.front();
  c.common.batch = 1024;
  r.lambda = 1.0f;
  if (env_id == "CartPole-v1") {
    r.lr_q = 3e-4f;
    c.alpha = 5.0f;
  } else if (env_id == "Acrobot-v1") {
    r.lr_q = 3e-4f;
    c.alpha = 1.0f;
  } else {  // LunarLander-v3
    r.lr_q = 1e-3f;
    c.alpha = 1.0f;
  }
  return c;
}

struct CqlTrainer::Buffers {
  DeviceDataset data;  // resident on the backend
  DeviceArray<std::uint64_t> sampler_seeds;
  SampledBatches batches;  // one stream
  // hidden: the activations of Q on s (for the backward); next_hidden: scratch of the two
  // forwards on s', which need no backward.
  DeviceArray<float> hidden, next_hidden, q_s, q_next, q_target_next, grad_q;
};

CqlTrainer::CqlTrainer(Backend& backend, const Dataset& data, CqlConfig config)
    : Trainer(backend, Algo::kCql, static_cast<int>(config.common.replicas.size()), kNumCounters),
      config_(std::move(config)),
      num_actions_(data.num_actions),
      q_(backend, "q", MlpSpec{data.obs_dim, config_.common.hidden, data.num_actions}, replicas(),
         kQStep),
      target_(backend, "target", q_.layout.spec(), replicas(), -1),
      buffers_(std::make_unique<Buffers>()) {
  config_.validate();
  register_network(q_);
  register_network(target_);
  Buffers& b = *buffers_;
  b.data = upload_training_dataset(backend_, data);
  const TrainerConfig& c = config_.common;
  const int R = replicas();
  const std::size_t B = static_cast<std::size_t>(c.batch);
  const std::size_t A = static_cast<std::size_t>(num_actions_);

  std::vector<std::uint64_t> seeds(static_cast<std::size_t>(R));
  std::vector<StepSize> lr(static_cast<std::size_t>(R));
  for (int r = 0; r < R; ++r) {
    const ReplicaConfig& rc = c.replicas[static_cast<std::size_t>(r)];
    seeds[static_cast<std::size_t>(r)] = derive_seed(rc.seed, kFirstNetworkInitStream);
    lr[static_cast<std::size_t>(r)] = StepSize{rc.lr_q, 0.0f, 0, 0};
  }
  q_.initialise(backend_, seeds, c.init_gain, lr);
  update_target();
  b.sampler_seeds = upload_sampler_seeds(backend_, c.replicas);

  const std::size_t rows = static_cast<std::size_t>(R) * B;
  b.batches = SampledBatches(backend_, R, c.batch, data.obs_dim);
  const std::size_t hidden = std::max<std::size_t>(1, rows * q_.layout.hidden_total());
  b.hidden = backend_.allocate_array<float>(hidden);
  b.next_hidden = backend_.allocate_array<float>(hidden);
  b.q_s = backend_.allocate_array<float>(rows * A);
  b.q_next = backend_.allocate_array<float>(rows * A);
  b.q_target_next = backend_.allocate_array<float>(rows * A);
  b.grad_q = backend_.allocate_array<float>(rows * A);
  backend_.synchronize();
}

CqlTrainer::~CqlTrainer() = default;

void CqlTrainer::iteration_body() {
  Buffers& b = *buffers_;
  const TrainerConfig& c = config_.common;
  const int R = replicas(), B = c.batch;
  const std::size_t pair_stride = b.batches.pair_stride;
  const float* obs = b.batches.obs(0);
  const float* next_obs = b.batches.next_obs(0);
  b.batches.sample(backend_, b.data.view, b.sampler_seeds.data(), iteration_counter(), 0);
  backend_.mlp_forward(q_.layout, R, B, q_.params.data(), obs, pair_stride, b.hidden.data(),
                       b.q_s.data());
  backend_.mlp_forward(q_.layout, R, B, q_.params.data(), next_obs, pair_stride,
                       b.next_hidden.data(), b.q_next.data());
  backend_.mlp_forward(q_.layout, R, B, target_.params.data(), next_obs, pair_stride,
                       b.next_hidden.data(), b.q_target_next.data());
  CqlArgs loss;
  loss.replicas = R;
  loss.batch = B;
  loss.actions = num_actions_;
  loss.gamma = c.gamma;
  loss.alpha = config_.alpha;
  loss.q = b.q_s.data();
  loss.q_next = b.q_next.data();
  loss.q_target_next = b.q_target_next.data();
  loss.action = b.batches.actions(0);
  loss.reward = b.batches.rewards(0);
  loss.mask = b.batches.masks(0);
  loss.grad_q = b.grad_q.data();
  loss.metrics = metrics();
  backend_.cql_loss(loss);
  backend_.mlp_backward(q_.layout, R, B, q_.params.data(), obs, pair_stride, b.hidden.data(),
                        b.grad_q.data(), q_.grads.data(), nullptr);
  q_.adam_step(backend_, c.adam, counters());
  backend_.increment(iteration_counter());
}

void CqlTrainer::update_target() {
  backend_.copy_device(target_.params.data(), q_.params.data(), q_.total() * sizeof(float));
}

void CqlTrainer::train(std::int64_t n) {
  repeat_in_periods(n, config_.target_update_every, [this] { update_target(); });
}

}  // namespace gladius
