// Evaluating policies in the environments of gladius/envs.hpp: policies of a trained Q network
// (greedy and softmax), batched over the copies of a VectorEnv, and the return statistics.
//
// Evaluation runs episodes on several environment copies at once, so a Q network evaluates
// every copy's observation in one forward. Episode k of a run starts from reset(seed + k) and
// the policy's random choices in it are keyed by seed + k as well, so each episode's outcome,
// and therefore every statistic, depends on the seed only: not on how many copies ran or in
// which order the episodes finished.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gladius/backend.hpp"
#include "gladius/mlp.hpp"

namespace gladius {

// Chooses actions for `num_slots()` environment copies at once. Each slot runs one episode at
// a time; begin_episode() keys the slot's random stream by the episode's seed.
class BatchPolicy {
 public:
  virtual ~BatchPolicy() = default;
  virtual int num_slots() const = 0;
  virtual void begin_episode(int slot, std::uint64_t seed) = 0;
  // observations: num_slots() x obs_dim, row i for slot i; actions: num_slots() entries. Only
  // rows with active[i] != 0 are read and written (the other slots have no episode running).
  virtual void act(std::span<const float> observations, std::span<const std::uint8_t> active,
                   std::span<int> actions) = 0;
  virtual std::string name() const = 0;
};

enum class QPolicyKind {
  kGreedy,   // argmax_a Q(s, a), ties to the lowest action
  kSoftmax,  // a ~ pi^Q(.|s) = softmax(Q(s, .) / lambda), the policy Off-GLADIUS learns
};

// "greedy" or "softmax"; throws std::invalid_argument otherwise.
QPolicyKind parse_q_policy_kind(std::string_view name);

// Throws std::invalid_argument, starting with `origin` and naming both shapes, when a Q network
// of `spec` cannot act in `env_id` (its input is not the observation dimension or its outputs
// are not the action count).
void check_q_network_fits(const MlpSpec& spec, std::string_view env_id, const std::string& origin);

// The behaviour filter of a Q policy (gladius/support_filter.hpp): a behaviour network of
// `spec` with R x MlpLayout(spec).stride() host floats in `params` (copied to the backend), and
// each replica's threshold tau (0: that replica acts on all actions).
struct SupportFilter {
  MlpSpec spec;
  std::span<const float> params;
  std::vector<float> tau;
};

// A policy of the Q network `layout` with parameters `q_params` (layout.stride() host floats,
// copied to the backend). All slots go through one Backend::mlp_forward per act().
// `lambda` is used by kSoftmax only. With `filter` (one replica), both kinds act only on the
// actions it admits. With members = M > 1, q_params holds M networks (M x layout.stride()) and
// the policy acts on their mean Q (an ensemble; the members' Q's are added in order, then
// divided by M). The backend must outlive the policy.
std::unique_ptr<BatchPolicy> make_q_policy(Backend& backend, const MlpLayout& layout,
                                           std::span<const float> q_params, QPolicyKind kind,
                                           float lambda, int num_slots,
                                           const SupportFilter* filter = nullptr, int members = 1);

// The policies of R = lambdas.size() Q networks at once: q_params holds R x layout.stride()
// host floats, and slot s acts for replica s / slots_per_replica (with that replica's lambda).
// Every act() is one forward over all R x slots_per_replica slots; each replica's actions are
// exactly those of make_q_policy with its own parameters. For evaluate_replica_policies. With
// members = M > 1, each of the R policies is an ensemble: q_params holds R x M networks, policy
// r's members being networks r x M .. r x M + M - 1, and policy r acts exactly as make_q_policy
// with those M members (the filter then holds one behaviour network and tau per policy).
std::unique_ptr<BatchPolicy> make_replica_q_policy(Backend& backend, const MlpLayout& layout,
                                                   std::span<const float> q_params,
                                                   QPolicyKind kind, std::vector<float> lambdas,
                                                   int slots_per_replica,
                                                   const SupportFilter* filter = nullptr,
                                                   int members = 1);

// Runs one gladius::Policy (gladius/policies.hpp) per slot, made by make_policy(spec, env_id,
// episode seed) at the start of every episode: "random", "heuristic", "heuristic:EPS".
// "ppo:FILE" runs the PPO policy saved by train_ppo (gladius/ppo.hpp), with probability
// `random_action_prob` per step replaced by a uniform random action. "greedy" and "softmax"
// need a Q network: use make_q_policy. Throws std::invalid_argument naming the accepted forms.
std::unique_ptr<BatchPolicy> make_batch_policy(std::string_view spec, std::string_view env_id,
                                               int num_slots, double random_action_prob = 0.0);

struct EvaluationSummary {
  int episodes = 0;
  double mean = 0;  // of the episode returns
  double std = 0;   // population standard deviation (ddof 0, as numpy and SB3 report it)
  double min = 0;
  double max = 0;
  double mean_length = 0;
  std::vector<double> returns;  // per episode, in episode order
  std::vector<std::int64_t> lengths;
};

// Runs `episodes` episodes of `policy` in `env_id` on min(episodes, policy.num_slots())
// copies; episode k starts from reset(seed + k). Throws std::invalid_argument when episodes < 1.
EvaluationSummary evaluate_policy(std::string_view env_id, BatchPolicy& policy, int episodes,
                                  std::uint64_t seed);

// R = replicas policies evaluated side by side, as if evaluate_policy(env_id, policy of
// replica r, episodes, seed) ran for each r: `policy` has replicas x episodes slots, slot s
// acting for replica s / episodes (make_replica_q_policy), and replica r's episode e starts from
// reset(seed + e). All replicas x episodes episodes run at once, one act() per step for all.
std::vector<EvaluationSummary> evaluate_replica_policies(std::string_view env_id,
                                                         BatchPolicy& policy, int replicas,
                                                         int episodes, std::uint64_t seed);

// The statistics of EvaluationSummary for given returns and lengths (same size, not empty).
EvaluationSummary summarize_episodes(std::vector<double> returns,
                                     std::vector<std::int64_t> lengths);

}  // namespace gladius
