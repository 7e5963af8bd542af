// gladius._gladius.Model: a checkpoint's acting network evaluated on host arrays (docs/DESIGN.md
// section 14). Q comes from the CPU backend's float32 forward (cpu::mlp_forward_reference runs
// the backend's chunks on one thread), so the numbers are those `gladius q` prints; V and pi
// come from soft_policy, the one definition both backends and `gladius q` use.
//
// The observations are read where they lie (any DLPack or buffer-protocol array of float32 on
// the CPU, C-contiguous: numpy, a CPU torch tensor) and the results are written into arrays the
// caller receives, with the GIL released while the network runs.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "gladius/checkpoint.hpp"
#include "gladius/mlp.hpp"
#include "gladius/soft_bellman.hpp"
#include "gladius/support_filter.hpp"
#include "gladius/trainer.hpp"
#include "host/cpu/mlp_reference.hpp"
#include "numpy_arrays.hpp"

namespace nb = nanobind;

namespace gladius::python {
namespace {

using Observations = nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

// Rows per forward: bounds the activation cache whatever the number of observations (a
// forward row's result depends on that row alone, so slicing changes no number).
constexpr std::size_t kRowsPerSlice = 4096;

class Model {
 public:
  explicit Model(const std::string& checkpoint_or_run)
      : file_(resolve_checkpoint(checkpoint_or_run)),
        checkpoint_(load_checkpoint(file_)),
        layout_(checkpoint_.acting_network().spec) {}

  std::string file() const { return file_.string(); }
  std::string algo() const { return std::string(algo_name(checkpoint_.algo())); }
  std::int64_t iteration() const { return checkpoint_.iteration(); }
  int replicas() const { return checkpoint_.replicas(); }
  int obs_dim() const { return layout_.spec().input_dim; }
  int num_actions() const { return layout_.spec().output_dim; }
  std::vector<int> hidden() const { return layout_.spec().hidden; }
  std::vector<float> lambdas() const {
    std::vector<float> l;
    for (const ReplicaConfig& r : checkpoint_.common().replicas) l.push_back(r.lambda);
    return l;
  }
  std::vector<float> support_filters() const {
    std::vector<float> t;
    for (const ReplicaConfig& r : checkpoint_.common().replicas) t.push_back(r.support_filter);
    return t;
  }
  std::vector<std::string> network_names() const {
    std::vector<std::string> names;
    for (const NetworkState& n : checkpoint_.state.networks) names.push_back(n.name);
    return names;
  }

  // (N, A) outputs of the acting network.
  nb::object q(const Observations& obs, int replica) const {
    const std::size_t rows = check(obs, replica);
    std::vector<float> q(rows * static_cast<std::size_t>(num_actions()));
    {
      nb::gil_scoped_release release;
      forward(checkpoint_.acting_network(), obs.data(), rows, replica, q.data());
    }
    return numpy_array(std::move(q), {rows, static_cast<std::size_t>(num_actions())});
  }

  // (N,) soft values V = lambda logsumexp(Q / lambda).
  nb::object value(const Observations& obs, int replica) const {
    std::vector<float> q, pi;
    std::vector<float> v = soft(obs, replica, q, pi);
    return numpy_array(std::move(v), {v.size()});
  }

  // (N, A) soft policies pi = softmax(Q / lambda).
  nb::object policy(const Observations& obs, int replica) const {
    std::vector<float> q, pi;
    const std::size_t rows = soft(obs, replica, q, pi).size();
    return numpy_array(std::move(pi), {rows, static_cast<std::size_t>(num_actions())});
  }

  // (N,) greedy actions, argmax Q over the actions the behaviour filter admits at `tau`
  // (gladius/support_filter.hpp; negative: the replica's training value, 0: every action).
  nb::object act(const Observations& obs, int replica, float tau) const {
    const std::size_t rows = check(obs, replica);
    const ReplicaConfig& trained = checkpoint_.common().replicas.at(std::size_t(replica));
    if (tau < 0.0f) tau = trained.support_filter;
    if (!(tau <= 1.0f)) throw std::invalid_argument("support_filter must lie in [0, 1]");
    const NetworkState* behavior = checkpoint_.state.find_network("behavior");
    if (tau > 0.0f && behavior == nullptr) {
      throw std::invalid_argument(file_.string() +
                                  " holds no behaviour network (trained without "
                                  "--support-filter): act with support_filter=0");
    }
    const std::size_t a = static_cast<std::size_t>(num_actions());
    std::vector<float> q(rows * a), logits;
    std::vector<std::int64_t> actions(rows);
    {
      nb::gil_scoped_release release;
      forward(checkpoint_.acting_network(), obs.data(), rows, replica, q.data());
      if (tau > 0.0f) {
        logits.resize(rows * a);
        forward(*behavior, obs.data(), rows, replica, logits.data());
      }
      for (std::size_t row = 0; row < rows; ++row) {
        const float* qr = q.data() + row * a;
        actions[row] = tau > 0.0f ? filtered_greedy_action(qr, logits.data() + row * a,
                                                           static_cast<int>(a), tau)
                                  : std::max_element(qr, qr + a) - qr;
      }
    }
    return numpy_array(std::move(actions), {rows});
  }

  // The layers of a network of one replica, in order: (W, b) with W of shape (out, in), as
  // torch.nn.Linear stores its weight.
  nb::list layers(int replica, const std::string& network) const {
    check_replica(replica);
    const NetworkState& n =
        network.empty() ? checkpoint_.acting_network() : checkpoint_.state.network(network);
    const MlpLayout layout(n.spec);
    if (n.spec.normalizes()) {
      // (W, b) pairs describe a plain ReLU MLP: without the gains and the normalisation they
      // would rebuild a network that computes something else.
      throw std::invalid_argument("network '" + n.name + "' (" + n.spec.describe() +
                                  ") has layer norm, which layers(), state_dict() and "
                                  "to_torch() cannot express; q(), value(), policy() and act() "
                                  "run it as trained");
    }
    const std::vector<float> params = n.replica_params(replica);
    nb::list out;
    for (const LayerSlice& layer : layout.layers()) {
      const auto w = params.begin() + static_cast<std::ptrdiff_t>(layer.weight_offset);
      const auto b = params.begin() + static_cast<std::ptrdiff_t>(layer.bias_offset);
      const std::size_t in = static_cast<std::size_t>(layer.in);
      const std::size_t o = static_cast<std::size_t>(layer.out);
      out.append(nb::make_tuple(
          numpy_array(std::vector<float>(w, w + static_cast<std::ptrdiff_t>(o * in)), {o, in}),
          numpy_array(std::vector<float>(b, b + static_cast<std::ptrdiff_t>(o)), {o})));
    }
    return out;
  }

 private:
  void check_replica(int replica) const {
    if (replica < 0 || replica >= replicas()) {
      throw std::out_of_range("replica " + std::to_string(replica) +
                              " is out of range: " + file_.string() + " holds replicas 0.." +
                              std::to_string(replicas() - 1));
    }
  }

  std::size_t check(const Observations& obs, int replica) const {
    check_replica(replica);
    if (obs.shape(1) != static_cast<std::size_t>(obs_dim())) {
      throw std::invalid_argument("observations of shape (" + std::to_string(obs.shape(0)) + ", " +
                                  std::to_string(obs.shape(1)) + "): the network " +
                                  layout_.spec().describe() + " takes " +
                                  std::to_string(obs_dim()) + " values per observation");
    }
    if (obs.shape(0) > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
      throw std::invalid_argument("at most " + std::to_string(std::numeric_limits<int>::max()) +
                                  " observations per call");
    }
    return obs.shape(0);
  }

  // The outputs of `network` (of the acting network's input and output sizes) for `rows` rows.
  void forward(const NetworkState& network, const float* obs, std::size_t rows, int replica,
               float* out) const {
    const MlpLayout layout(network.spec);
    const std::vector<float> params = network.replica_params(replica);
    const std::size_t d = static_cast<std::size_t>(obs_dim());
    const std::size_t a = static_cast<std::size_t>(num_actions());
    std::vector<float> hidden(std::max<std::size_t>(1, kRowsPerSlice * layout.hidden_total()));
    for (std::size_t row = 0; row < rows; row += kRowsPerSlice) {
      const std::size_t n = std::min(kRowsPerSlice, rows - row);
      cpu::mlp_forward_reference<float>(layout, static_cast<int>(n), params.data(), obs + row * d,
                                        hidden.data(), out + row * a);
    }
  }

  // V per row; q and pi receive Q and pi (N x A).
  std::vector<float> soft(const Observations& obs, int replica, std::vector<float>& q,
                          std::vector<float>& pi) const {
    const std::size_t rows = check(obs, replica);
    const std::size_t a = static_cast<std::size_t>(num_actions());
    const float lambda = checkpoint_.common().replicas.at(static_cast<std::size_t>(replica)).lambda;
    q.assign(rows * a, 0.0f);
    pi.assign(rows * a, 0.0f);
    std::vector<float> v(rows);
    nb::gil_scoped_release release;
    forward(checkpoint_.acting_network(), obs.data(), rows, replica, q.data());
    for (std::size_t row = 0; row < rows; ++row) {
      v[row] = soft_policy(q.data() + row * a, static_cast<int>(a), lambda, pi.data() + row * a);
    }
    return v;
  }

  std::filesystem::path file_;
  Checkpoint checkpoint_;
  MlpLayout layout_;
};

}  // namespace

void bind_model(nb::module_& m) {
  nb::class_<Model>(m, "Model", "A checkpoint's acting network (Q, or OptiDICE's policy).")
      .def(nb::init<const std::string&>(), nb::arg("checkpoint"),
           "Loads a checkpoint file, or a run folder's latest checkpoint.")
      .def_prop_ro("file", &Model::file)
      .def_prop_ro("algo", &Model::algo)
      .def_prop_ro("iteration", &Model::iteration)
      .def_prop_ro("replicas", &Model::replicas)
      .def_prop_ro("obs_dim", &Model::obs_dim)
      .def_prop_ro("num_actions", &Model::num_actions)
      .def_prop_ro("hidden", &Model::hidden)
      .def_prop_ro("lambdas", &Model::lambdas)
      .def_prop_ro("network_names", &Model::network_names)
      .def_prop_ro("support_filters", &Model::support_filters)
      .def("q", &Model::q, nb::arg("obs"), nb::arg("replica"))
      .def("value", &Model::value, nb::arg("obs"), nb::arg("replica"))
      .def("policy", &Model::policy, nb::arg("obs"), nb::arg("replica"))
      .def("act", &Model::act, nb::arg("obs"), nb::arg("replica"), nb::arg("support_filter"))
      .def("layers", &Model::layers, nb::arg("replica"), nb::arg("network"));
}

}  // namespace gladius::python
