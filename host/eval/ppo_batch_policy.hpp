// The PPO policy of a saved policy file as a BatchPolicy: a ~ softmax(logits(s)), mixed per
// step with uniform random actions (the paper's behaviour data mixes in 30%).
#pragma once

#include <memory>

#include "gladius/evaluation.hpp"
#include "gladius/ppo.hpp"

namespace gladius::eval {

std::unique_ptr<BatchPolicy> make_ppo_batch_policy(const PpoPolicyFile& file, int num_slots,
                                                   double random_action_prob);

}  // namespace gladius::eval
