// The Trainer base (gladius/trainer.hpp): what every algorithm shares around its
// iteration_body(), written once.
#include "gladius/trainer.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "host/core/trainer_support.hpp"

namespace gladius {

Trainer::Trainer(Backend& backend, Algo algo, int replicas, int num_counters)
    : backend_(backend),
      algo_(algo),
      replicas_(replicas),
      graph_key_(unique_graph_key(std::string(algo_name(algo)))) {
  counters_ = backend_.allocate_array<std::int64_t>(static_cast<std::size_t>(num_counters));
  metrics_ = backend_.allocate_array<float>(static_cast<std::size_t>(replicas) * kNumMetrics);
}

Trainer::~Trainer() = default;

void Trainer::register_network(const Network& network) {
  if (network.replicas != replicas_ || network.step_counter >= static_cast<int>(counters_.size()) ||
      network.step_counter == 0) {
    throw std::logic_error("Trainer::register_network: " + network.name +
                           " does not fit the trainer's replicas and counters");
  }
  networks_.push_back(&network);
}

void Trainer::train(std::int64_t n) {
  repeat_iterations(n);
}

void Trainer::repeat_iterations(std::int64_t n, std::string_view phase) {
  if (n <= 0) return;
  const std::string key = phase.empty() ? graph_key_ : graph_key_ + "/" + std::string(phase);
  backend_.repeat(
      key, [this] { iteration_body(); }, n);
  iteration_ += n;
}

void Trainer::repeat_in_periods(std::int64_t n, std::int64_t period,
                                const std::function<void()>& at_period_end,
                                std::string_view phase) {
  // The configs refuse a period below 1; this keeps the modulo below defined for any caller.
  if (period < 1) {
    throw std::invalid_argument("repeat_in_periods needs a period of at least 1 (got " +
                                std::to_string(period) + ")");
  }
  while (n > 0) {
    const std::int64_t chunk = std::min(n, period - iteration_ % period);
    repeat_iterations(chunk, phase);
    n -= chunk;
    if (iteration_ % period == 0) at_period_end();
  }
}

TrainingMetrics Trainer::read_metrics() {
  return read_and_reset_metrics(backend_, metrics_.data(), replicas_, iteration_);
}

std::optional<ProbeDiagnostics> Trainer::probe(const std::vector<float>&, int) const {
  return std::nullopt;
}

const MlpLayout& Trainer::q_layout() const {
  return networks_.front()->layout;
}

std::vector<float> Trainer::q_params() const {
  const Network& q = *networks_.front();
  return download(backend_, q.params.data(), q.total());
}

std::vector<float> Trainer::evaluate_q(int replica, const std::vector<float>& obs, int rows) const {
  if (replica < 0 || replica >= replicas_) throw std::out_of_range("replica index");
  const Network& q = *networks_.front();
  const std::size_t d = static_cast<std::size_t>(q.layout.spec().input_dim);
  if (rows <= 0 || obs.size() != static_cast<std::size_t>(rows) * d) {
    throw std::invalid_argument("evaluate_q: expected rows x " + std::to_string(d) +
                                " observation values");
  }
  return evaluate_mlp(backend_, q.layout, q.replica_params(replica), obs, rows);
}

const Network& Trainer::network(std::string_view name) const {
  for (const Network* n : networks_) {
    if (n->name == name) return *n;
  }
  throw std::invalid_argument("the trainer has no network '" + std::string(name) + "'");
}

TrainerState Trainer::save_state() const {
  TrainerState s;
  s.iteration = iteration_;
  s.replicas = replicas_;
  const std::vector<std::int64_t> counters = download(backend_, counters_.data(), counters_.size());
  for (const Network* n : networks_) {
    NetworkState ns;
    ns.name = n->name;
    ns.spec = n->layout.spec();
    ns.optimized = n->optimized();
    ns.params = download(backend_, n->params.data(), n->total());
    if (n->optimized()) {
      ns.adam_step = counters.at(static_cast<std::size_t>(n->step_counter));
      ns.adam_m = download(backend_, n->adam_m.data(), n->total());
      ns.adam_v = download(backend_, n->adam_v.data(), n->total());
    }
    s.networks.push_back(std::move(ns));
  }
  s.metric_sums = download(backend_, metrics_.data(), metrics_.size());
  return s;
}

void Trainer::restore_state(const TrainerState& s) {
  auto refuse = [](const std::string& what) {
    throw std::invalid_argument("restore_state: " + what);
  };
  if (s.replicas != replicas_) {
    refuse("the state holds " + std::to_string(s.replicas) + " replicas, the trainer " +
           std::to_string(replicas_));
  }
  if (s.iteration < 0) refuse("iteration " + std::to_string(s.iteration) + " is negative");
  for (const NetworkState& ns : s.networks) {
    const bool known = std::any_of(networks_.begin(), networks_.end(),
                                   [&](const Network* n) { return n->name == ns.name; });
    if (!known) refuse("the state holds a network '" + ns.name + "' this trainer does not have");
  }
  std::vector<std::int64_t> counters(counters_.size(), 0);
  counters[0] = s.iteration;
  for (const Network* n : networks_) {
    const NetworkState* ns = s.find_network(n->name);
    if (ns == nullptr) {
      refuse("the state has no network '" + n->name + "' (it holds " +
             (s.networks.empty() ? std::string("none") : s.network_names()) + ")");
    }
    if (!(ns->spec == n->layout.spec())) {
      refuse("network " + n->name + " is " + ns->spec.describe() + " in the state but " +
             n->layout.spec().describe() + " in the trainer");
    }
    if (ns->optimized != n->optimized()) {
      refuse("network " + n->name + (n->optimized() ? " has no" : " has") +
             " Adam state in the state");
    }
    auto check_size = [&](const std::vector<float>& v, const char* what) {
      if (v.size() != n->total()) {
        refuse("network " + n->name + " " + what + " has " + std::to_string(v.size()) +
               " floats, expected " + std::to_string(n->total()));
      }
    };
    check_size(ns->params, "params");
    if (n->optimized()) {
      check_size(ns->adam_m, "Adam m");
      check_size(ns->adam_v, "Adam v");
      if (ns->adam_step < 0) refuse("network " + n->name + " has a negative Adam step count");
      counters[static_cast<std::size_t>(n->step_counter)] = ns->adam_step;
    }
  }
  if (!s.metric_sums.empty() && s.metric_sums.size() != metrics_.size()) {
    refuse("the metric sums hold " + std::to_string(s.metric_sums.size()) + " floats, expected " +
           std::to_string(metrics_.size()));
  }
  // Every check passed: nothing was changed before this point.
  for (const Network* n : networks_) {
    const NetworkState& ns = *s.find_network(n->name);
    backend_.copy_to_device(n->params.data(), ns.params.data(), n->total() * sizeof(float));
    if (n->optimized()) {
      backend_.copy_to_device(n->adam_m.data(), ns.adam_m.data(), n->total() * sizeof(float));
      backend_.copy_to_device(n->adam_v.data(), ns.adam_v.data(), n->total() * sizeof(float));
    }
  }
  upload(backend_, counters_, counters);
  if (s.metric_sums.empty()) {
    backend_.fill_zero(metrics_.data(), metrics_.size() * sizeof(float));
  } else {
    backend_.copy_to_device(metrics_.data(), s.metric_sums.data(), metrics_.size() * sizeof(float));
  }
  iteration_ = s.iteration;
}

ReplicaState Trainer::state(int replica) const {
  if (replica < 0 || replica >= replicas_) throw std::out_of_range("replica index");
  ReplicaState s;
  auto take = [&](const Network& n, std::vector<float>& params, std::vector<float>& m,
                  std::vector<float>& v) {
    const std::size_t o = static_cast<std::size_t>(replica) * n.stride();
    params = download(backend_, n.params.data() + o, n.stride());
    if (n.optimized()) {
      m = download(backend_, n.adam_m.data() + o, n.stride());
      v = download(backend_, n.adam_v.data() + o, n.stride());
    } else {
      m.assign(n.stride(), 0.0f);
      v.assign(n.stride(), 0.0f);
    }
  };
  take(*networks_.at(0), s.q_params, s.q_adam_m, s.q_adam_v);
  if (networks_.size() > 1) take(*networks_[1], s.xi_params, s.xi_adam_m, s.xi_adam_v);
  return s;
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
