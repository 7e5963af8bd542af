# Evaluation of policies (Q networks, reference policies, PPO), dataset collection, and the PPO
# behaviour policy.
set(gladius_eval_sources
  eval/episode_runner.cpp
  eval/q_policy.cpp
  eval/ppo_batch_policy.cpp
  eval/make_batch_policy.cpp
  eval/evaluate.cpp
  eval/collect.cpp
  eval/ppo_config.cpp
  eval/ppo_trainer.cpp
  eval/ppo_policy_file.cpp
)
