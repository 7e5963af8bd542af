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
#include <stdexcept>
#include <string>

#include "gladius/off_gladius_trainer.hpp"

#include "host/core/trainer_support.hpp"

namespace gladius {
namespace {

enum Counter : int { kIteration = 0, kQStep = 1, kXiStep = 2, kNumCounters = 3 };

}  // namespace

struct OffGladiusTrainer::Buffers {
  DeviceDataset data;  // resident on the backend
  // Networks: parameters, gradients and Adam moments, R x stride each.
  DeviceArray<float> q_params, q_grads, q_m, q_v;
  DeviceArray<float> xi_params, xi_grads, xi_m, xi_v;
  // Per-replica settings.
  DeviceArray<StepSize> q_step_size, xi_step_size;
  DeviceArray<float> lambda;
  DeviceArray<DescentShape> descent_shape;
  DeviceArray<std::uint64_t> sampler_seeds;
  DeviceArray<std::int64_t> counters;
  // The iteration's xi_steps + 1 batches (streams 0 .. xi_steps) and their activations.
  SampledBatches batches;
  DeviceArray<float> q_next_hidden, q_next;  // Q on the s' rows of every xi-step batch
  DeviceArray<float> q_hidden, q_out, grad_q;
  DeviceArray<float> xi_hidden, xi_out, grad_xi;
  DeviceArray<float> metrics;
};

OffGladiusTrainer::OffGladiusTrainer(Backend& backend, const Dataset& data, OffGladiusConfig config)
    : backend_(backend),
      config_(std::move(config)),
      q_layout_(MlpSpec{data.obs_dim, config_.hidden, data.num_actions}),
      xi_layout_(MlpSpec{data.obs_dim, config_.hidden, data.num_actions}),
      num_actions_(data.num_actions),
      graph_key_(unique_graph_key("off-gladius")),
      buffers_(std::make_unique<Buffers>()) {
  config_.validate();
  Buffers& b = *buffers_;
  b.data = upload_training_dataset(backend_, data);
  const int R = replicas();
  const std::size_t B = static_cast<std::size_t>(config_.batch);
  const std::size_t A = static_cast<std::size_t>(num_actions_);

  const std::size_t qs = q_layout_.stride() * R, xs = xi_layout_.stride() * R;
  b.q_params = backend_.allocate_array<float>(qs);
  b.q_grads = backend_.allocate_array<float>(qs);
  b.q_m = backend_.allocate_array<float>(qs);
  b.q_v = backend_.allocate_array<float>(qs);
  b.xi_params = backend_.allocate_array<float>(xs);
  b.xi_grads = backend_.allocate_array<float>(xs);
  b.xi_m = backend_.allocate_array<float>(xs);
  b.xi_v = backend_.allocate_array<float>(xs);

  std::vector<float> q_init(qs), xi_init(xs), lambda(R);
  std::vector<StepSize> q_lr(R), xi_lr(R);
  std::vector<DescentShape> shape(R);
  const float reward_level = mean_reward_level(data, config_.gamma);
  for (int r = 0; r < R; ++r) {
    const ReplicaConfig& rc = config_.replicas[r];
    orthogonal_init(q_layout_, derive_seed(rc.seed, kFirstNetworkInitStream), config_.init_gain,
                    q_init.data() + r * q_layout_.stride());
    orthogonal_init(xi_layout_, derive_seed(rc.seed, kSecondNetworkInitStream), config_.init_gain,
                    xi_init.data() + r * xi_layout_.stride());
    const float bias = rc.init_bias_from_data ? reward_level : rc.init_bias;
    if (bias != 0.0f) {
      set_output_bias(q_layout_, bias, q_init.data() + r * q_layout_.stride());
      set_output_bias(xi_layout_, bias, xi_init.data() + r * xi_layout_.stride());
    }
    q_lr[r] = replica_step_size(config_, rc, rc.lr_q);
    xi_lr[r] = replica_step_size(config_, rc, rc.lr_xi);
    lambda[r] = rc.lambda;
    shape[r] = rc.descent_shape();
  }
  upload(backend_, b.q_params, q_init);
  upload(backend_, b.xi_params, xi_init);
  b.q_step_size = backend_.allocate_array<StepSize>(R);
  b.xi_step_size = backend_.allocate_array<StepSize>(R);
  b.lambda = backend_.allocate_array<float>(R);
  b.sampler_seeds = upload_sampler_seeds(backend_, config_.replicas);
  upload(backend_, b.q_step_size, q_lr);
  upload(backend_, b.xi_step_size, xi_lr);
  upload(backend_, b.lambda, lambda);
  b.descent_shape = backend_.allocate_array<DescentShape>(R);
  upload(backend_, b.descent_shape, shape);
  b.counters = backend_.allocate_array<std::int64_t>(kNumCounters);

  const std::size_t K = static_cast<std::size_t>(config_.xi_steps);
  b.batches = SampledBatches(backend_, R, config_.batch, data.obs_dim, batches_per_iteration());
  if (K > 0) {
    b.q_next_hidden = backend_.allocate_array<float>(
        std::max<std::size_t>(1, R * K * B * q_layout_.hidden_total()));
    b.q_next = backend_.allocate_array<float>(R * K * B * A);
  }
  b.q_hidden = backend_.allocate_array<float>(R * 2 * B * q_layout_.hidden_total());
  b.q_out = backend_.allocate_array<float>(R * 2 * B * A);
  b.grad_q = backend_.allocate_array<float>(R * 2 * B * A);
  b.xi_hidden = backend_.allocate_array<float>(R * B * xi_layout_.hidden_total());
  b.xi_out = backend_.allocate_array<float>(R * B * A);
  b.grad_xi = backend_.allocate_array<float>(R * B * A);
  b.metrics = backend_.allocate_array<float>(static_cast<std::size_t>(R) * kNumMetrics);
  backend_.synchronize();
}

OffGladiusTrainer::~OffGladiusTrainer() = default;

int OffGladiusTrainer::batches_per_iteration() const {
  return config_.xi_steps + 1;
}

void OffGladiusTrainer::sample_batches() {
  Buffers& b = *buffers_;
  b.batches.sample(backend_, b.data.view, b.sampler_seeds.data(), b.counters.data() + kIteration,
                   0);
  // Q is frozen during the xi steps: V(s') of all of them needs one forward, on the s' rows of
  // streams 0 .. xi_steps - 1, which follow one another (SampleArgs layout).
  const int K = config_.xi_steps, B = config_.batch;
  if (K == 0) return;
  backend_.mlp_forward(q_layout_, replicas(), K * B, b.q_params.data(), b.batches.next_obs(0),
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
  ascent.metrics = b.metrics.data();
  backend_.ascent_gradient(xi_layout_, b.xi_params.data(), s, pair_stride, b.xi_hidden.data(),
                           b.xi_out.data(), ascent, b.xi_grads.data());
  backend_.adam_step(AdamArgs{R, xi_layout_.stride(), b.xi_params.data(), b.xi_grads.data(),
                              b.xi_m.data(), b.xi_v.data(), b.xi_step_size.data(), config_.adam,
                              b.counters.data() + kXiStep, b.counters.data() + kIteration});
}

void OffGladiusTrainer::descent_step() {
  Buffers& b = *buffers_;
  const int R = replicas(), B = config_.batch, K = config_.xi_steps;
  const std::size_t pair_stride = b.batches.pair_stride;
  // The last stream's [s; s'] rows are contiguous (SampleArgs layout).
  const float* pair = b.batches.obs(K);
  backend_.mlp_forward(q_layout_, R, 2 * B, b.q_params.data(), pair, pair_stride, b.q_hidden.data(),
                       b.q_out.data());
  // xi is frozen here.
  backend_.mlp_forward(xi_layout_, R, B, b.xi_params.data(), pair, pair_stride, b.xi_hidden.data(),
                       b.xi_out.data());
  DescentArgs descent;
  descent.replicas = R;
  descent.batch = B;
  descent.actions = num_actions_;
  descent.gamma = config_.gamma;
  descent.lambda = b.lambda.data();
  descent.shape = b.descent_shape.data();
  descent.q = b.q_out.data();
  descent.xi = b.xi_out.data();
  descent.action = b.batches.actions(K);
  descent.reward = b.batches.rewards(K);
  descent.mask = b.batches.masks(K);
  descent.grad_q = b.grad_q.data();
  descent.metrics = b.metrics.data();
  backend_.soft_bellman_descent(descent);
  backend_.mlp_backward(q_layout_, R, 2 * B, b.q_params.data(), pair, pair_stride,
                        b.q_hidden.data(), b.grad_q.data(), b.q_grads.data(), nullptr);
  backend_.adam_step(AdamArgs{R, q_layout_.stride(), b.q_params.data(), b.q_grads.data(),
                              b.q_m.data(), b.q_v.data(), b.q_step_size.data(), config_.adam,
                              b.counters.data() + kQStep, b.counters.data() + kIteration});
}

void OffGladiusTrainer::iteration_body() {
  sample_batches();
  for (int k = 0; k < config_.xi_steps; ++k) ascent_step(k);
  descent_step();
  backend_.increment(buffers_->counters.data() + kIteration);
}

void OffGladiusTrainer::train(std::int64_t n) {
  if (n <= 0) return;
  backend_.repeat(
      graph_key_, [this] { iteration_body(); }, n);
  iteration_ += n;
}

TrainingMetrics OffGladiusTrainer::read_metrics() {
  return read_and_reset_metrics(backend_, buffers_->metrics.data(), replicas(), iteration_);
}

std::vector<float> OffGladiusTrainer::q_params() const {
  const Buffers& b = *buffers_;
  return download(backend_, b.q_params.data(),
                  q_layout_.stride() * static_cast<std::size_t>(replicas()));
}

ReplicaState OffGladiusTrainer::state(int replica) const {
  if (replica < 0 || replica >= replicas()) throw std::out_of_range("replica index");
  const Buffers& b = *buffers_;
  const std::size_t qs = q_layout_.stride(), xs = xi_layout_.stride();
  const std::size_t qo = replica * qs, xo = replica * xs;
  ReplicaState s;
  s.q_params = download(backend_, b.q_params.data() + qo, qs);
  s.q_adam_m = download(backend_, b.q_m.data() + qo, qs);
  s.q_adam_v = download(backend_, b.q_v.data() + qo, qs);
  s.xi_params = download(backend_, b.xi_params.data() + xo, xs);
  s.xi_adam_m = download(backend_, b.xi_m.data() + xo, xs);
  s.xi_adam_v = download(backend_, b.xi_v.data() + xo, xs);
  return s;
}

void OffGladiusTrainer::restore(int replica, const ReplicaState& s) {
  if (replica < 0 || replica >= replicas()) throw std::out_of_range("replica index");
  const std::size_t qs = q_layout_.stride(), xs = xi_layout_.stride();
  auto put = [&](float* dst, const std::vector<float>& src, std::size_t n, const char* what) {
    if (src.size() != n) {
      throw std::invalid_argument(std::string("restore: ") + what + " has " +
                                  std::to_string(src.size()) + " floats, expected " +
                                  std::to_string(n));
    }
    backend_.copy_to_device(dst, src.data(), n * sizeof(float));
  };
  Buffers& b = *buffers_;
  put(b.q_params.data() + replica * qs, s.q_params, qs, "q_params");
  put(b.q_m.data() + replica * qs, s.q_adam_m, qs, "q_adam_m");
  put(b.q_v.data() + replica * qs, s.q_adam_v, qs, "q_adam_v");
  put(b.xi_params.data() + replica * xs, s.xi_params, xs, "xi_params");
  put(b.xi_m.data() + replica * xs, s.xi_adam_m, xs, "xi_adam_m");
  put(b.xi_v.data() + replica * xs, s.xi_adam_v, xs, "xi_adam_v");
}

void OffGladiusTrainer::set_iteration(std::int64_t iteration) {
  if (iteration < 0) throw std::invalid_argument("iteration must be non-negative");
  const std::vector<std::int64_t> counters = {iteration, iteration, iteration * config_.xi_steps};
  upload(backend_, buffers_->counters, counters);
  iteration_ = iteration;
}

ProbeDiagnostics OffGladiusTrainer::probe(const std::vector<float>& probe_obs, int rows) const {
  const Buffers& b = *buffers_;
  const int R = replicas();
  const std::size_t d = static_cast<std::size_t>(q_layout_.spec().input_dim);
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
  norms(b.q_grads.data(), q_layout_.stride(), p.q_grad_norm);
  norms(b.xi_grads.data(), xi_layout_.stride(), p.xi_grad_norm);

  // Every replica's Q on the same probe rows (input replica stride 0).
  const std::size_t n = static_cast<std::size_t>(rows), A = static_cast<std::size_t>(num_actions_);
  auto input = backend_.allocate_array<float>(probe_obs.size());
  auto hidden =
      backend_.allocate_array<float>(std::max<std::size_t>(1, R * n * q_layout_.hidden_total()));
  auto output = backend_.allocate_array<float>(R * n * A);
  upload(backend_, input, probe_obs);
  backend_.mlp_forward(q_layout_, R, rows, b.q_params.data(), input.data(), 0, hidden.data(),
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
  return p;
}

std::vector<float> OffGladiusTrainer::evaluate_q(int replica, const std::vector<float>& obs,
                                                 int rows) const {
  if (replica < 0 || replica >= replicas()) throw std::out_of_range("replica index");
  const std::size_t d = static_cast<std::size_t>(q_layout_.spec().input_dim);
  if (rows <= 0 || obs.size() != rows * d) {
    throw std::invalid_argument("evaluate_q: expected rows x " + std::to_string(d) +
                                " observation values");
  }
  return evaluate_mlp(backend_, q_layout_, buffers_->q_params.data() + replica * q_layout_.stride(),
                      obs, rows);
}

std::vector<float> evaluate_mlp(Backend& backend, const MlpLayout& layout, const float* params,
                                const std::vector<float>& obs, int rows) {
  const std::size_t n = static_cast<std::size_t>(rows);
  auto input = backend.allocate_array<float>(obs.size());
  auto hidden = backend.allocate_array<float>(std::max<std::size_t>(1, n * layout.hidden_total()));
  auto output = backend.allocate_array<float>(n * layout.spec().output_dim);
  backend.copy_to_device(input.data(), obs.data(), obs.size() * sizeof(float));
  backend.mlp_forward(layout, 1, rows, params, input.data(), 0, hidden.data(), output.data());
  return download(backend, output.data(), output.size());
}

}  // namespace gladius
