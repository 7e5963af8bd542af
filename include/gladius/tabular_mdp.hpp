// Small random tabular MDPs with one-hot observations: the ground truth for convergence tests
// and for the quick-start demo, where the soft-optimal Q* is known exactly.
#pragma once

#include <cstdint>
#include <vector>

#include "gladius/dataset.hpp"

namespace gladius {

struct TabularMdp {
  int states = 0;
  int actions = 0;
  std::vector<double> transition;   // states x actions x states: P(s' | s, a)
  std::vector<double> reward;       // states x actions: mean reward
  std::vector<double> termination;  // states x actions: probability that (s, a) terminates
  double reward_noise = 0.0;        // standard deviation of the Gaussian reward noise

  // Dirichlet(1)-like random transitions, rewards uniform in [-1, 1], termination
  // probabilities uniform in [0, max_termination].
  static TabularMdp random(int states, int actions, std::uint64_t seed,
                           double max_termination = 0.1, double reward_noise = 0.1);

  // The maximum-likelihood MDP of the transitions in `data` (one-hot observations): counted
  // transitions, mean rewards, termination frequencies. Every (s, a) must occur.
  static TabularMdp empirical(const Dataset& data, int states, int actions);
};

// Soft-optimal Q* (states x actions) by soft value iteration:
//   Q(s,a) = R(s,a) + gamma (1 - term(s,a)) sum_s' P(s'|s,a) V(s'),
//   V(s) = lambda logsumexp_a Q(s,a)/lambda,
// iterated until the largest change is below `tolerance`.
std::vector<double> soft_value_iteration(const TabularMdp& mdp, double gamma, double lambda,
                                         double tolerance = 1e-12);

// Episodes of the uniform random policy from uniform start states, each at most `horizon`
// steps (truncated there) and ended early by termination; one-hot observations.
std::vector<Episode> sample_tabular_episodes(const TabularMdp& mdp, int episodes, int horizon,
                                             std::uint64_t seed);

// The one-hot observation of state s.
std::vector<float> one_hot(int state, int states);

}  // namespace gladius
