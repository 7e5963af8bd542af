#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "gladius/mlp.hpp"
#include "gladius/trainer_config.hpp"
#include "host/core/config_check.hpp"

namespace gladius {
namespace {

using config_checks::check;
using config_checks::positive_finite;
using config_checks::str;

}  // namespace

void TrainerConfig::validate() const {
  check(std::isfinite(gamma) && gamma >= 0 && gamma < 1, "gamma", str(gamma),
        "a discount in [0, 1)");
  check(batch > 0 && batch <= kMaxBatch, "batch", str(batch),
        "a positive batch size of at most " + str(kMaxBatch));
  check(iterations >= 0 && iterations <= kMaxIterations, "iterations", str(iterations),
        "a non-negative count of at most " + str(kMaxIterations));
  check(log_every >= 1, "log_every", str(log_every), "a positive interval");
  check(positive_finite(init_gain), "init_gain", str(init_gain), "a positive gain");
  for (std::size_t i = 0; i < hidden.size(); ++i) {
    check(hidden[i] > 0 && hidden[i] <= MlpSpec::kMaxWidth, "hidden[" + str(i) + "]",
          str(hidden[i]), "a positive width of at most " + str(MlpSpec::kMaxWidth));
  }
  check(adam.beta1 >= 0 && adam.beta1 < 1, "adam_beta1", str(adam.beta1), "a value in [0, 1)");
  check(adam.beta2 >= 0 && adam.beta2 < 1, "adam_beta2", str(adam.beta2), "a value in [0, 1)");
  check(positive_finite(adam.eps), "adam_eps", str(adam.eps), "a positive epsilon");
  check(!replicas.empty(), "replicas", "[]", "at least one replica");
  for (std::size_t i = 0; i < replicas.size(); ++i) {
    const ReplicaConfig& r = replicas[i];
    const std::string prefix = replicas.size() == 1 ? "" : "replica[" + str(i) + "].";
    check(positive_finite(r.lr_q), prefix + "lr_q", str(r.lr_q), "a positive learning rate");
    check(positive_finite(r.lr_xi), prefix + "lr_xi", str(r.lr_xi), "a positive learning rate");
    check(positive_finite(r.lambda), prefix + "lambda", str(r.lambda), "a positive temperature");
    check(std::isfinite(r.debias_weight) && r.debias_weight >= 0 && r.debias_weight <= 1,
          prefix + "debias_weight", str(r.debias_weight), "a weight in [0, 1] (1: the paper)");
    check(std::isfinite(r.huber) && r.huber >= 0, prefix + "huber", str(r.huber),
          "a non-negative Huber threshold (0: squared residuals)");
    check(std::isfinite(r.debias_cap) && r.debias_cap >= 0 && r.debias_cap <= 1,
          prefix + "debias_cap", str(r.debias_cap),
          "a cap c in [0, 1] of the correction at c times the TD term (0: off)");
    check(std::isfinite(r.grad_clip) && r.grad_clip >= 0, prefix + "grad_clip", str(r.grad_clip),
          "a non-negative clipping value (0: off)");
    check(std::isfinite(r.weight_decay) && r.weight_decay >= 0 && r.weight_decay < 1,
          prefix + "weight_decay", str(r.weight_decay), "a decoupled weight decay in [0, 1)");
    check(std::isfinite(r.lr_decay) && r.lr_decay >= 0 && r.lr_decay <= 1, prefix + "lr_decay",
          str(r.lr_decay), "a decay rate k in [0, 1] of lr / (1 + k t) (0: off)");
    check(std::isfinite(r.init_bias), prefix + "init_bias", str(r.init_bias), "a finite value");
    check(std::isfinite(r.support_filter) && r.support_filter >= 0 && r.support_filter <= 1,
          prefix + "support_filter", str(r.support_filter),
          "a threshold in [0, 1] of the behaviour filter (0: off)");
  }
  check_ensembles();
}

void TrainerConfig::check_ensembles() const {
  const std::size_t n = replicas.size();
  check(ensemble >= 1 && ensemble <= kMaxEnsemble && static_cast<std::size_t>(ensemble) <= n &&
            n % static_cast<std::size_t>(ensemble) == 0,
        "ensemble", str(ensemble),
        "a member count that divides the " + str(n) +
            " replicas (with --seeds S, --ensemble K trains S x K replicas)");
  const auto k = static_cast<std::size_t>(ensemble);
  for (std::size_t first = 0; first < n; first += k) {
    for (std::size_t m = first + 1; m < first + k; ++m) {
      ReplicaConfig alike = replicas[m];
      alike.seed = replicas[first].seed;
      if (!(alike == replicas[first])) {
        throw std::invalid_argument(
            "ensemble = " + str(ensemble) + ": replicas " + str(first) + " and " + str(m) +
            " act as one policy but differ in more than their seed; the members of an "
            "ensemble are consecutive replicas alike in every setting but the seed");
      }
    }
    std::unordered_map<std::uint64_t, std::size_t> member_of_seed;
    for (std::size_t m = first; m < first + k; ++m) {
      const auto [it, fresh] = member_of_seed.emplace(replicas[m].seed, m);
      if (!fresh) {
        throw std::invalid_argument("ensemble = " + str(ensemble) + ": replicas " +
                                    str(it->second) + " and " + str(m) +
                                    " of one ensemble share the seed " + str(replicas[m].seed) +
                                    " and would train the same networks; give each member its "
                                    "own seed");
      }
    }
  }
}

void TrainerConfig::refuse_off_gladius_options(const char* algo) const {
  if (layer_norm) {
    throw std::invalid_argument(std::string(algo) +
                                ": layer_norm is an Off-GLADIUS option; turn it off (--layer-norm "
                                "0) or train Off-GLADIUS");
  }
  for (std::size_t i = 0; i < replicas.size(); ++i) {
    if (replicas[i].average_q) {
      throw std::invalid_argument(std::string(algo) + ": replica " + str(i) +
                                  " sets average_q, an Off-GLADIUS option; turn it off or train "
                                  "Off-GLADIUS");
    }
    if (replicas[i].support_filter != 0.0f) {
      throw std::invalid_argument(std::string(algo) + ": replica " + str(i) +
                                  " sets support_filter, an Off-GLADIUS option; set it to 0 or "
                                  "train Off-GLADIUS");
    }
  }
}

}  // namespace gladius
