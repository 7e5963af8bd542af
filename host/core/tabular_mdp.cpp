#include "gladius/tabular_mdp.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "gladius/philox.hpp"
#include "gladius/soft_bellman.hpp"

namespace gladius {
namespace {

// A small sequential generator over Philox: draw k of stream `key`.
class PhiloxStream {
 public:
  explicit PhiloxStream(std::uint64_t key) : key_(key) {}
  double uniform() {  // [0, 1)
    const Philox4x32 out =
        philox4x32_10(Philox4x32{{static_cast<std::uint32_t>(count_),
                                  static_cast<std::uint32_t>(count_ >> 32), 0x74616275u, 0}},
                      key_);
    ++count_;
    return (static_cast<double>(out.v[0] >> 5) * 67108864.0 + (out.v[1] >> 6)) / 9007199254740992.0;
  }
  double gaussian() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  int below(int n) { return std::min(n - 1, static_cast<int>(uniform() * n)); }

 private:
  std::uint64_t key_;
  std::uint64_t count_ = 0;
};

}  // namespace

std::vector<float> one_hot(int state, int states) {
  std::vector<float> v(static_cast<std::size_t>(states), 0.0f);
  v.at(static_cast<std::size_t>(state)) = 1.0f;
  return v;
}

TabularMdp TabularMdp::random(int states, int actions, std::uint64_t seed, double max_termination,
                              double reward_noise) {
  if (states < 1 || actions < 1) throw std::invalid_argument("tabular MDP needs states, actions");
  TabularMdp m;
  m.states = states;
  m.actions = actions;
  m.reward_noise = reward_noise;
  PhiloxStream rng(seed);
  const std::size_t sa = static_cast<std::size_t>(states) * actions;
  m.transition.resize(sa * states);
  m.reward.resize(sa);
  m.termination.resize(sa);
  for (std::size_t i = 0; i < sa; ++i) {
    double total = 0;
    for (int t = 0; t < states; ++t) {
      const double w = -std::log(1.0 - rng.uniform());  // Exp(1): a Dirichlet(1) row
      m.transition[i * states + t] = w;
      total += w;
    }
    for (int t = 0; t < states; ++t) m.transition[i * states + t] /= total;
    m.reward[i] = 2.0 * rng.uniform() - 1.0;
    m.termination[i] = max_termination * rng.uniform();
  }
  return m;
}

TabularMdp TabularMdp::empirical(const Dataset& data, int states, int actions) {
  if (data.obs_dim != states || data.num_actions != actions) {
    throw std::invalid_argument("empirical MDP: dataset is not one-hot over " +
                                std::to_string(states) + " states and " + std::to_string(actions) +
                                " actions");
  }
  TabularMdp m;
  m.states = states;
  m.actions = actions;
  const std::size_t sa = static_cast<std::size_t>(states) * actions;
  m.transition.assign(sa * states, 0.0);
  m.reward.assign(sa, 0.0);
  m.termination.assign(sa, 0.0);
  std::vector<double> count(sa, 0.0), continuing(sa, 0.0);
  auto state_of = [&](const float* obs) {
    return static_cast<int>(std::max_element(obs, obs + states) - obs);
  };
  for (std::int64_t i = 0; i < data.size(); ++i) {
    const int s = state_of(&data.obs[static_cast<std::size_t>(i) * states]);
    const std::size_t k = static_cast<std::size_t>(s) * actions + data.action[i];
    count[k] += 1;
    m.reward[k] += data.reward[i];
    if (data.terminated[i] != 0) {
      m.termination[k] += 1;
    } else {
      const int t = state_of(&data.next_obs[static_cast<std::size_t>(i) * states]);
      m.transition[k * states + t] += 1;
      continuing[k] += 1;
    }
  }
  for (std::size_t k = 0; k < sa; ++k) {
    if (count[k] == 0) {
      throw std::invalid_argument("empirical MDP: state-action pair " + std::to_string(k) +
                                  " never occurs in the dataset");
    }
    m.reward[k] /= count[k];
    m.termination[k] /= count[k];
    for (int t = 0; t < states; ++t) {
      m.transition[k * states + t] =
          continuing[k] > 0 ? m.transition[k * states + t] / continuing[k] : 1.0 / states;
    }
  }
  return m;
}

std::vector<double> soft_value_iteration(const TabularMdp& mdp, double gamma, double lambda,
                                         double tolerance) {
  const int S = mdp.states, A = mdp.actions;
  std::vector<double> q(static_cast<std::size_t>(S) * A, 0.0), v(S, 0.0);
  for (int sweep = 0; sweep < 1000000; ++sweep) {
    for (int s = 0; s < S; ++s) v[s] = soft_value(&q[static_cast<std::size_t>(s) * A], A, lambda);
    double change = 0;
    for (std::size_t k = 0; k < q.size(); ++k) {
      double expected = 0;
      for (int t = 0; t < S; ++t) expected += mdp.transition[k * S + t] * v[t];
      const double next = mdp.reward[k] + gamma * (1.0 - mdp.termination[k]) * expected;
      change = std::max(change, std::abs(next - q[k]));
      q[k] = next;
    }
    if (change < tolerance) return q;
  }
  throw std::runtime_error("soft value iteration did not converge");
}

std::vector<Episode> sample_tabular_episodes(const TabularMdp& mdp, int episodes, int horizon,
                                             std::uint64_t seed) {
  PhiloxStream rng(seed ^ 0x65706973ull);
  const int S = mdp.states, A = mdp.actions;
  std::vector<Episode> out(static_cast<std::size_t>(episodes));
  for (Episode& e : out) {
    int s = rng.below(S);
    auto push_obs = [&](int state) {
      const std::vector<float> o = one_hot(state, S);
      e.observations.insert(e.observations.end(), o.begin(), o.end());
    };
    push_obs(s);
    for (int t = 0; t < horizon; ++t) {
      const int a = rng.below(A);
      const std::size_t k = static_cast<std::size_t>(s) * A + a;
      const bool terminated = rng.uniform() < mdp.termination[k];
      double u = rng.uniform(), acc = 0;
      int next = S - 1;
      for (int c = 0; c < S; ++c) {
        acc += mdp.transition[k * S + c];
        if (u < acc) {
          next = c;
          break;
        }
      }
      e.actions.push_back(a);
      e.rewards.push_back(mdp.reward[k] + mdp.reward_noise * rng.gaussian());
      e.terminations.push_back(terminated ? 1 : 0);
      e.truncations.push_back(!terminated && t + 1 == horizon ? 1 : 0);
      push_obs(next);
      s = next;
      if (terminated) break;
    }
  }
  return out;
}

}  // namespace gladius
