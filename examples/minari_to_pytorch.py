# %% [markdown]
# # From a Minari dataset to a PyTorch policy with gladius
#
# 1. Collect a CartPole-v1 dataset with minari's own DataCollector on gymnasium's environment.
# 2. Train Off-GLADIUS on it with `gladius.train` (five seeds at once, as replicas).
# 3. Load the best replica's Q network into `torch.nn.Sequential`.
# 4. Play its greedy policy in `gymnasium.make("CartPole-v1")`.
#
# Needs: `pip install . "minari[create,hdf5]" pillow gymnasium torch` (see README.md, Python).
# Runs in about a minute on 2 CPU cores. The dataset goes where minari keeps datasets
# (MINARI_DATASETS_PATH, default ~/.minari/datasets).

# %%
import os

import gymnasium as gym
import minari
import numpy as np
import torch

import gladius

DATASET_ID = "cartpole/gladius-example-v0"
ITERATIONS = int(os.environ.get("GLADIUS_EXAMPLE_ITERS", "1500"))

# %% [markdown]
# ## 1. Collect: a pole-heading controller that acts at random 30% of the time

# %%
if DATASET_ID in minari.list_local_datasets():
    minari.delete_dataset(DATASET_ID)
collector = minari.DataCollector(gym.make("CartPole-v1"), data_format="hdf5")
rng = np.random.default_rng(0)
for episode in range(100):
    obs, _ = collector.reset(seed=episode)
    done = False
    while not done:
        if rng.random() < 0.3:
            action = int(rng.integers(2))
        else:
            action = int(obs[2] + 0.5 * obs[3] > 0)  # push towards where the pole falls
        obs, _, terminated, truncated, _ = collector.step(action)
        done = terminated or truncated
dataset = collector.create_dataset(
    dataset_id=DATASET_ID,
    eval_env="CartPole-v1",
    algorithm_name="noisy pole-heading controller",
    author="gladius example",
    author_email="example@gladius.invalid",
    code_permalink="examples/minari_to_pytorch.py",
    description="CartPole-v1, a pole-heading controller with 30% random actions",
    ref_min_score=9.0,
    ref_max_score=500.0,
)
print(f"{dataset.total_episodes} episodes, {dataset.total_steps} steps")

# %% [markdown]
# ## 2. Train: any `gladius train` flag is a keyword (dashes as underscores)

# %%
def progress(point):
    print(f"iteration {point['iteration']:5d}  eval_return per replica "
          f"{np.round(point['eval_return'], 1)}")


run = gladius.train(
    dataset,                 # or the id DATASET_ID, or a path
    env="CartPole-v1",       # evaluate every replica in gladius's CartPole during training
    backend="cpu",
    seeds=5,
    iters=ITERATIONS,
    hidden=[64, 64],
    batch=256,
    log_every=250,
    eval_every=250,
    callback=progress,
    verbose=False,
)
final = run.metrics["eval_return"][-1]
best = int(np.argmax(final))
print(f"run folder {run.dir}; replica {best} returns {final[best]:.1f}")

# %% [markdown]
# ## 3. Load into PyTorch

# %%
model = gladius.load(run.dir)   # the latest checkpoint of the run
layers = []
for i, (weight, _) in enumerate(model.layers(best)):
    layers += [torch.nn.ReLU()] if i else []
    layers.append(torch.nn.Linear(weight.shape[1], weight.shape[0]))
net = torch.nn.Sequential(*layers)
net.load_state_dict(model.state_dict(best))   # keys "0.weight", "0.bias", "2.weight", ...
print(net)

# %% [markdown]
# ## 4. Evaluate in Gymnasium's own CartPole-v1

# %%
env = gym.make("CartPole-v1")
returns = []
for episode in range(20):
    obs, _ = env.reset(seed=10_000 + episode)
    total, done = 0.0, False
    while not done:
        with torch.no_grad():
            q = net(torch.from_dlpack(obs[None, :]))  # the observation's memory, no copy
        obs, reward, terminated, truncated, _ = env.step(int(q.argmax()))
        total += reward
        done = terminated or truncated
    returns.append(total)
print(f"greedy policy in gymnasium.make('CartPole-v1'): mean return {np.mean(returns):.1f} "
      f"over {len(returns)} episodes")
