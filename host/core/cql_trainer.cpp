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
#include <nlohmann/json.hpp>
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
  c.common = OffGladiusConfig::paper_defaults(env_id);  // throws for other environments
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
  DeviceArray<float> q_params, q_grads, q_m, q_v, target_params;
  DeviceArray<StepSize> step_size;
  DeviceArray<std::uint64_t> sampler_seeds;
  DeviceArray<std::int64_t> counters;
  SampledBatches batches;  // one stream
  // hidden: the activations of Q on s (for the backward); next_hidden: scratch of the two
  // forwards on s', which need no backward.
  DeviceArray<float> hidden, next_hidden, q_s, q_next, q_target_next, grad_q;
  DeviceArray<float> metrics;
};

CqlTrainer::CqlTrainer(Backend& backend, const Dataset& data, CqlConfig config)
    : backend_(backend),
      config_(std::move(config)),
      q_layout_(MlpSpec{data.obs_dim, config_.common.hidden, data.num_actions}),
      num_actions_(data.num_actions),
      buffers_(std::make_unique<Buffers>()) {
  graph_key_ = unique_graph_key("cql");
  config_.validate();
  Buffers& b = *buffers_;
  b.data = upload_training_dataset(backend_, data);
  const OffGladiusConfig& c = config_.common;
  const int R = replicas();
  const std::size_t B = static_cast<std::size_t>(c.batch);
  const std::size_t A = static_cast<std::size_t>(num_actions_);

  const std::size_t qs = q_layout_.stride() * static_cast<std::size_t>(R);
  b.q_params = backend_.allocate_array<float>(qs);
  b.q_grads = backend_.allocate_array<float>(qs);
  b.q_m = backend_.allocate_array<float>(qs);
  b.q_v = backend_.allocate_array<float>(qs);
  b.target_params = backend_.allocate_array<float>(qs);
  std::vector<float> init(qs);
  std::vector<StepSize> lr(static_cast<std::size_t>(R));
  for (int r = 0; r < R; ++r) {
    const ReplicaConfig& rc = c.replicas[static_cast<std::size_t>(r)];
    orthogonal_init(q_layout_, derive_seed(rc.seed, kFirstNetworkInitStream), c.init_gain,
                    init.data() + static_cast<std::size_t>(r) * q_layout_.stride());
    lr[static_cast<std::size_t>(r)] = StepSize{rc.lr_q, 0.0f, 0, 0};
  }
  upload(backend_, b.q_params, init);
  upload(backend_, b.target_params, init);
  b.step_size = backend_.allocate_array<StepSize>(static_cast<std::size_t>(R));
  b.sampler_seeds = upload_sampler_seeds(backend_, c.replicas);
  upload(backend_, b.step_size, lr);
  b.counters = backend_.allocate_array<std::int64_t>(kNumCounters);

  const std::size_t rows = static_cast<std::size_t>(R) * B;
  b.batches = SampledBatches(backend_, R, c.batch, data.obs_dim);
  const std::size_t hidden = std::max<std::size_t>(1, rows * q_layout_.hidden_total());
  b.hidden = backend_.allocate_array<float>(hidden);
  b.next_hidden = backend_.allocate_array<float>(hidden);
  b.q_s = backend_.allocate_array<float>(rows * A);
  b.q_next = backend_.allocate_array<float>(rows * A);
  b.q_target_next = backend_.allocate_array<float>(rows * A);
  b.grad_q = backend_.allocate_array<float>(rows * A);
  b.metrics = backend_.allocate_array<float>(static_cast<std::size_t>(R) * kNumMetrics);
  backend_.synchronize();
}

CqlTrainer::~CqlTrainer() = default;

void CqlTrainer::iteration_body() {
  Buffers& b = *buffers_;
  const OffGladiusConfig& c = config_.common;
  const int R = replicas(), B = c.batch;
  const std::size_t pair_stride = b.batches.pair_stride;
  const float* obs = b.batches.obs(0);
  const float* next_obs = b.batches.next_obs(0);
  b.batches.sample(backend_, b.data.view, b.sampler_seeds.data(), b.counters.data() + kIteration,
                   0);
  backend_.mlp_forward(q_layout_, R, B, b.q_params.data(), obs, pair_stride, b.hidden.data(),
                       b.q_s.data());
  backend_.mlp_forward(q_layout_, R, B, b.q_params.data(), next_obs, pair_stride,
                       b.next_hidden.data(), b.q_next.data());
  backend_.mlp_forward(q_layout_, R, B, b.target_params.data(), next_obs, pair_stride,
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
  loss.metrics = b.metrics.data();
  backend_.cql_loss(loss);
  backend_.mlp_backward(q_layout_, R, B, b.q_params.data(), obs, pair_stride, b.hidden.data(),
                        b.grad_q.data(), b.q_grads.data(), nullptr);
  backend_.adam_step(AdamArgs{R, q_layout_.stride(), b.q_params.data(), b.q_grads.data(),
                              b.q_m.data(), b.q_v.data(), b.step_size.data(), c.adam,
                              b.counters.data() + kQStep, b.counters.data() + kIteration});
  backend_.increment(b.counters.data() + kIteration);
}

void CqlTrainer::update_target() {
  const Buffers& b = *buffers_;
  backend_.copy_device(b.target_params.data(), b.q_params.data(),
                       b.q_params.size() * sizeof(float));
}

void CqlTrainer::train(std::int64_t n) {
  const std::int64_t period = config_.target_update_every;
  while (n > 0) {
    const std::int64_t chunk = std::min(n, period - iteration_ % period);
    backend_.repeat(
        graph_key_, [this] { iteration_body(); }, chunk);
    iteration_ += chunk;
    n -= chunk;
    if (iteration_ % period == 0) update_target();
  }
}

TrainingMetrics CqlTrainer::read_metrics() {
  return read_and_reset_metrics(backend_, buffers_->metrics.data(), replicas(), iteration_);
}

std::vector<float> CqlTrainer::q_params() const {
  const Buffers& b = *buffers_;
  return download(backend_, b.q_params.data(),
                  q_layout_.stride() * static_cast<std::size_t>(replicas()));
}

ReplicaState CqlTrainer::state(int replica) const {
  if (replica < 0 || replica >= replicas()) throw std::out_of_range("replica index");
  const Buffers& b = *buffers_;
  const std::size_t qs = q_layout_.stride(), o = static_cast<std::size_t>(replica) * qs;
  ReplicaState s;
  s.q_params = download(backend_, b.q_params.data() + o, qs);
  s.q_adam_m = download(backend_, b.q_m.data() + o, qs);
  s.q_adam_v = download(backend_, b.q_v.data() + o, qs);
  s.xi_params = download(backend_, b.target_params.data() + o, qs);
  s.xi_adam_m.assign(qs, 0.0f);
  s.xi_adam_v.assign(qs, 0.0f);
  return s;
}

void CqlTrainer::restore(int replica, const ReplicaState& s) {
  if (replica < 0 || replica >= replicas()) throw std::out_of_range("replica index");
  const std::size_t qs = q_layout_.stride(), o = static_cast<std::size_t>(replica) * qs;
  auto put = [&](float* dst, const std::vector<float>& src, const char* what) {
    if (src.size() != qs) {
      throw std::invalid_argument(std::string("restore: ") + what + " has " +
                                  std::to_string(src.size()) + " floats, expected " +
                                  std::to_string(qs));
    }
    backend_.copy_to_device(dst + o, src.data(), qs * sizeof(float));
  };
  Buffers& b = *buffers_;
  put(b.q_params.data(), s.q_params, "q_params");
  put(b.q_m.data(), s.q_adam_m, "q_adam_m");
  put(b.q_v.data(), s.q_adam_v, "q_adam_v");
  put(b.target_params.data(), s.xi_params, "target (xi_params)");
}

void CqlTrainer::set_iteration(std::int64_t iteration) {
  if (iteration < 0) throw std::invalid_argument("iteration must be non-negative");
  const std::vector<std::int64_t> counters = {iteration, iteration};
  upload(backend_, buffers_->counters, counters);
  iteration_ = iteration;
}

std::vector<float> CqlTrainer::evaluate_q(int replica, const std::vector<float>& obs,
                                          int rows) const {
  if (replica < 0 || replica >= replicas()) throw std::out_of_range("replica index");
  const std::size_t d = static_cast<std::size_t>(q_layout_.spec().input_dim);
  if (rows <= 0 || obs.size() != static_cast<std::size_t>(rows) * d) {
    throw std::invalid_argument("evaluate_q: expected rows x " + std::to_string(d) +
                                " observation values");
  }
  return evaluate_mlp(
      backend_, q_layout_,
      buffers_->q_params.data() + static_cast<std::size_t>(replica) * q_layout_.stride(), obs,
      rows);
}

Checkpoint make_checkpoint(const CqlTrainer& trainer) {
  Checkpoint c;
  c.algo = "cql";
  c.algo_settings = nlohmann::json{{"alpha", trainer.config().alpha},
                                   {"target_update_every", trainer.config().target_update_every}}
                        .dump();
  c.q_spec = trainer.q_layout().spec();
  c.xi_spec = c.q_spec;
  c.config = trainer.config().common;
  c.iteration = trainer.iteration();
  for (int r = 0; r < trainer.replicas(); ++r) c.replicas.push_back(trainer.state(r));
  return c;
}

}  // namespace gladius
