#!/usr/bin/env python3
"""Writes the Gymnasium reference files that tests/cpu/envs compares the C++ environments with.

    pip install "gymnasium[box2d]==1.4.0"
    python3 tests/data/make_gymnasium_references.py

CartPole-v1 and Acrobot-v1: trajectories from fixed start states (set through env.unwrapped.state
after reset, as Gymnasium's own tests do) under fixed action sequences, step by step: action,
float32 observation, reward, terminated, truncated. Actions chosen by a controller are recorded,
so the C++ test replays the same sequence without re-deciding.

LunarLander-v3: pybox2d (Box2D 2.3) and the system Box2D 2.4 differ, so only episode statistics
are compared, for the random policy and Gymnasium's heuristic() controller:
  - "numpy_stream": Gymnasium as shipped (numpy's generator), 100 episodes on seeds 0-99 (the
    numbers docs/DESIGN.md quotes) and 1000 on seeds 0-999;
  - "gladius_stream": Gymnasium with its np_random replaced by a Python port of gladius's
    EnvRng (host/envs/env_rng.hpp), so terrain, initial push, engine dispersion and random
    actions are the very draws the C++ port makes for the same seed; the per-seed returns then
    differ only through the physics engine, and the C++ test compares them paired.
"""

import json
import os

import gymnasium as gym
import numpy as np
from gymnasium.envs.box2d.lunar_lander import heuristic

OUT_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "gymnasium")


def fmt32(x):
    """A float32 written with 9 significant digits: enough to round-trip exactly."""
    return float(f"{float(x):.9g}")


def record(env_id, name, start_state, choose_action, reset_seed=0):
    """One episode from `start_state` (None keeps reset's own), actions from choose_action."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=reset_seed)
    if start_state is not None:
        env.unwrapped.state = np.array(start_state, dtype=np.float64)
        start = [float(v) for v in start_state]
    else:
        start = [float(v) for v in env.unwrapped.state]
        obs = None
    episode = {"name": name, "start_state": start, "actions": [], "observations": [],
               "rewards": [], "terminated": [], "truncated": []}
    step = 0
    while True:
        action = int(choose_action(step, obs, env.unwrapped.state))
        obs, reward, terminated, truncated, _ = env.step(action)
        episode["actions"].append(action)
        episode["observations"].append([fmt32(v) for v in obs])
        episode["rewards"].append(float(reward))
        episode["terminated"].append(bool(terminated))
        episode["truncated"].append(bool(truncated))
        step += 1
        if terminated or truncated:
            break
    env.close()
    print(f"  {env_id} {name}: {step} steps, terminated={terminated}, truncated={truncated}")
    return episode


def random_actions(n, seed, n_actions):
    actions = np.random.default_rng(seed).integers(0, n_actions, size=1000)
    return lambda step, obs, state: actions[step]


def cart_pole_references():
    env_id = "CartPole-v1"

    # Lean plus damped angular velocity: balances for the whole 500 steps.
    def balance(step, obs, state):
        return int(state[2] + 0.5 * state[3] > 0)

    return {
        "env_id": env_id,
        "episodes": [
            record(env_id, "balanced_until_truncation", [0.01, -0.02, 0.03, 0.04], balance),
            record(env_id, "random_actions_pole_falls", [0.0, 0.0, 0.05, 0.0],
                   random_actions(1000, 1, 2)),
            record(env_id, "always_left", [-0.03, 0.02, -0.01, 0.03], lambda *_: 0),
            record(env_id, "cart_leaves_track", [2.35, 1.0, 0.0, 0.0], lambda *_: 1),
            record(env_id, "cart_leaves_track_left", [-2.3, -1.5, 0.01, 0.0], lambda *_: 0),
        ],
    }


def acrobot_references():
    env_id = "Acrobot-v1"

    # The motor's power is torque * dtheta2: push with the second joint's velocity.
    def pump(step, obs, state):
        return 2 if state[3] > 0 else 0

    return {
        "env_id": env_id,
        "episodes": [
            # reset(seed=0)'s own float32 start state, kept as reset leaves it.
            record(env_id, "energy_pumping_swing_up", None, pump, reset_seed=0),
            record(env_id, "energy_pumping_from_rest", [0.0, 0.0, 0.0, 0.0], pump),
            record(env_id, "no_torque_until_truncation", [0.05, -0.05, 0.0, 0.0],
                   lambda *_: 1),
            record(env_id, "random_actions_until_truncation", [-0.08, 0.06, 0.02, -0.01],
                   random_actions(1000, 2, 3)),
            # Beyond the velocity bounds and near +-pi: exercises clipping and angle wrapping.
            record(env_id, "fast_spin_clipped_and_wrapped", [3.1, -3.1, 15.0, -30.0],
                   random_actions(1000, 3, 3)),
        ],
    }


M32 = 0xFFFFFFFF
# RngStream tags of host/envs/env_rng.hpp.
ENVIRONMENT_STREAM = 0x656E7673
RANDOM_POLICY_STREAM = 0x706C6379


def philox4x32_10(c, key):
    """Philox4x32-10 as include/gladius/philox.hpp computes it."""
    k0, k1 = key & M32, (key >> 32) & M32
    for _ in range(10):
        p0, p1 = 0xD2511F53 * c[0], 0xCD9E8D57 * c[2]
        c = [((p1 >> 32) ^ c[1] ^ k0) & M32, p1 & M32, ((p0 >> 32) ^ c[3] ^ k1) & M32, p0 & M32]
        k0, k1 = (k0 + 0x9E3779B9) & M32, (k1 + 0xBB67AE85) & M32
    return c


class GladiusRng:
    """gladius::envs::EnvRng, standing in for numpy's Generator where LunarLander calls it."""

    def __init__(self, stream, seed):
        self.stream, self.key, self.counter, self.spare = stream, seed, 0, None

    def next64(self):
        if self.spare is not None:
            value, self.spare = self.spare, None
            return value
        r = philox4x32_10([self.counter & M32, self.counter >> 32, self.stream, 0], self.key)
        self.counter += 1
        self.spare = (r[3] << 32) | r[2]
        return (r[1] << 32) | r[0]

    def uniform(self, low=0.0, high=1.0, size=None):
        draw = lambda: low + (high - low) * ((self.next64() >> 11) * 2.0**-53)
        if size is None:
            return draw()
        return np.array([draw() for _ in range(int(np.prod(size)))]).reshape(size)

    def below(self, n):
        return ((self.next64() >> 32) * n) >> 32


def lunar_lander_returns(policy, seeds, gladius_stream=False, per_episode=False):
    real_np_random = gym.core.seeding.np_random
    if gladius_stream:
        gym.core.seeding.np_random = lambda seed=None: (GladiusRng(ENVIRONMENT_STREAM, seed), seed)
    env = gym.make("LunarLander-v3")
    returns, lengths, landed = [], [], 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        actions = GladiusRng(RANDOM_POLICY_STREAM, seed)
        total, steps = 0.0, 0
        while True:
            if policy == "heuristic":
                action = heuristic(env, obs)
            else:
                action = actions.below(4) if gladius_stream else env.action_space.sample()
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            steps += 1
            if terminated or truncated:
                landed += int(terminated and reward == 100)
                break
        returns.append(total)
        lengths.append(steps)
    env.close()
    gym.core.seeding.np_random = real_np_random
    r = np.array(returns)
    extra = {"returns": [round(v, 3) for v in returns]} if per_episode else {}
    return {
        "episodes": len(seeds),
        "first_seed": seeds[0],
        "mean_return": round(float(r.mean()), 3),
        "std_return": round(float(r.std(ddof=1)), 3),
        "mean_length": round(float(np.mean(lengths)), 2),
        "landed_fraction": round(landed / len(seeds), 3),
        **extra,
    }


def lunar_lander_references():
    stats = {"env_id": "LunarLander-v3"}
    for policy in ("random", "heuristic"):
        stats[policy] = {
            "numpy_stream": {
                "seeds_0_99": lunar_lander_returns(policy, list(range(100))),
                "seeds_0_999": lunar_lander_returns(policy, list(range(1000))),
            },
            "gladius_stream": {
                "seeds_0_99": lunar_lander_returns(policy, list(range(100)), gladius_stream=True,
                                                   per_episode=True),
            },
        }
        print(f"  LunarLander-v3 {policy}: {stats[policy]}")
    return stats


def write(name, payload):
    payload = {"generator": "tests/data/make_gymnasium_references.py",
               "gymnasium_version": gym.__version__, **payload}
    path = os.path.join(OUT_DIR, name)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(payload, f, separators=(",", ":"))
        f.write("\n")
    os.replace(tmp, path)  # never leave a half-written reference behind
    print(f"wrote {name} ({os.path.getsize(path)} bytes)")


def main():
    os.makedirs(OUT_DIR, exist_ok=True)
    write("cart_pole_v1_trajectories.json", cart_pole_references())
    write("acrobot_v1_trajectories.json", acrobot_references())
    write("lunar_lander_v3_returns.json", lunar_lander_references())


if __name__ == "__main__":
    main()
