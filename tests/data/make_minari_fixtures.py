#!/usr/bin/env python3
"""Writes the Minari fixtures under tests/data/minari/ that gladius_data_tests read.

    pip install "minari==0.5.*" h5py numpy gymnasium pillow
    python tests/data/make_minari_fixtures.py            # rewrites tests/data/minari/
    python tests/data/make_minari_fixtures.py --check DIR  # reads a gladius-written dataset

Fixtures:
  cartpole-tiny-v0/          written by the real minari (create_dataset_from_buffers) from a
                             CartPole-v1 run; cartpole-tiny-v0.expected.json holds what minari
                             itself reads back from it, for exact comparisons.
  minari04-acrobot-tiny/     Minari 0.4 layout: no metadata.json, metadata in HDF5 root attributes.
  lenient-dtypes/            float64 observations, int32 actions, float32 rewards, uint8 flags.
  bad-*/                     one defect each (see BAD_FIXTURES); everything else is valid.

The hand-built files copy minari's layout (groups episode_{i} with attributes id and total_steps;
datasets observations, actions, rewards, terminations, truncations; h5py bools) but use
contiguous datasets, so each stays a few KB.
"""

import argparse
import json
import math
import os
import pathlib
import shutil
import sys
import tempfile

import h5py
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "minari"

CARTPOLE_BOX = {
    "type": "Box",
    "dtype": "float32",
    "shape": [4],
    "low": [-4.800000190734863, -math.inf, -0.41887903213500977, -math.inf],
    "high": [4.800000190734863, math.inf, 0.41887903213500977, math.inf],
}


def discrete(n, start=0):
    return {"type": "Discrete", "dtype": "int64", "start": start, "n": n}


# ---------------------------------------------------------------------------------------------
# The good dataset, written by minari itself.


def make_real_minari(out):
    os.environ["MINARI_DATASETS_PATH"] = tempfile.mkdtemp(prefix="gladius-minari-")
    import gymnasium as gym
    import minari
    from minari.data_collector import EpisodeBuffer

    # minari.DataCollector needs jax (minari[create]); building EpisodeBuffers by hand and
    # handing them to create_dataset_from_buffers writes the same files.
    env = gym.make("CartPole-v1", max_episode_steps=10)
    # Pushing one way topples the pole (terminated); alternating keeps it up until the time
    # limit (truncated).
    policies = [lambda t: 1, lambda t: t % 2, lambda t: 0]
    buffers = []
    for seed, policy in enumerate(policies):
        obs, _ = env.reset(seed=seed)
        observations, actions, rewards, terms, truncs = [obs], [], [], [], []
        while True:
            action = policy(len(actions))
            obs, reward, terminated, truncated, _ = env.step(action)
            observations.append(obs)
            actions.append(action)
            rewards.append(reward)
            terms.append(terminated)
            truncs.append(truncated)
            if terminated or truncated:
                break
        buffers.append(
            EpisodeBuffer(
                observations=np.asarray(observations),
                actions=np.asarray(actions),
                rewards=np.asarray(rewards),
                terminations=np.asarray(terms),
                truncations=np.asarray(truncs),
                seed=seed,
            )
        )
    dataset_id = "gladius/cartpole-tiny-v0"
    dataset = minari.create_dataset_from_buffers(
        dataset_id,
        buffers,
        env=env,
        algorithm_name="push-right / alternate / push-left",
        author="gladius",
        author_email="gladius@example.invalid",
        code_permalink="tests/data/make_minari_fixtures.py",
        description="Three tiny CartPole-v1 episodes for gladius's reader tests.",
    )
    source = pathlib.Path(dataset.spec.data_path).parent
    target = out / "cartpole-tiny-v0"
    shutil.copytree(source, target)

    # What minari reads back, independent of gladius's reader.
    reread = minari.load_dataset(dataset_id)
    expected = {"obs_dim": 4, "num_actions": 2, "episodes": []}
    for episode in reread.iterate_episodes():
        expected["episodes"].append(
            {
                "id": int(episode.id),
                "observations": np.asarray(episode.observations, dtype=np.float64).tolist(),
                "actions": np.asarray(episode.actions).tolist(),
                "rewards": np.asarray(episode.rewards, dtype=np.float64).tolist(),
                "terminations": [int(x) for x in episode.terminations],
                "truncations": [int(x) for x in episode.truncations],
            }
        )
    with open(out / "cartpole-tiny-v0.expected.json", "w") as f:
        json.dump(expected, f, indent=1)
        f.write("\n")


# ---------------------------------------------------------------------------------------------
# Hand-built files in minari's layout.


def base_episodes():
    """Three small episodes (T = 3, 4, 2), obs_dim 4, Discrete(2); values exact in float32."""
    episodes = []
    for e, steps in enumerate([3, 4, 2]):
        obs = np.array(
            [[e + 0.5 * t + 0.125 * k for k in range(4)] for t in range(steps + 1)], dtype=np.float32
        )
        episodes.append(
            {
                "observations": obs,
                "actions": np.array([(e + t) % 2 for t in range(steps)], dtype=np.int64),
                "rewards": np.array([1.0 + 0.25 * t for t in range(steps)], dtype=np.float64),
                "terminations": np.array([t == steps - 1 and e != 1 for t in range(steps)]),
                "truncations": np.array([t == steps - 1 and e == 1 for t in range(steps)]),
            }
        )
    return episodes


FIELDS = ("observations", "actions", "rewards", "terminations", "truncations")


def write_main_data(path, episodes, root_attrs=None):
    path.parent.mkdir(parents=True, exist_ok=True)
    # Newer-format groups (libver v108+) keep each file a few KB; minari itself writes the
    # earliest format, which cartpole-tiny-v0 covers.
    with h5py.File(path, "w", libver=("v108", "v110")) as f:
        for key, value in (root_attrs or {}).items():
            f.attrs[key] = value
        for i, ep in enumerate(episodes):
            group = f.create_group(f"episode_{i}")
            group.attrs["id"] = i
            group.attrs["total_steps"] = ep.get("total_steps", len(ep.get("actions", [])))
            for key in FIELDS:
                if key in ep:
                    group.create_dataset(key, data=ep[key])


def metadata(episodes, obs_space, act_space, dataset_id, env_spec=None, **overrides):
    meta = {
        "total_episodes": len(episodes),
        "total_steps": int(sum(len(ep.get("actions", [])) for ep in episodes)),
        "data_format": "hdf5",
        "observation_space": json.dumps(obs_space),
        "action_space": json.dumps(act_space),
        "env_spec": env_spec,
        "dataset_id": dataset_id,
        "minari_version": "0.5.4",
    }
    meta.update(overrides)
    return meta


def write_v05(folder, episodes, obs_space=None, act_space=None, **overrides):
    obs_space = obs_space or CARTPOLE_BOX
    act_space = act_space or discrete(2)
    write_main_data(folder / "data" / "main_data.hdf5", episodes)
    meta = metadata(episodes, obs_space, act_space, f"gladius/{folder.name}-v0", **overrides)
    with open(folder / "data" / "metadata.json", "w") as f:
        json.dump(meta, f)  # as minari does: NaN/Infinity stay bare tokens


# Acrobot-like numbers (obs_dim 6, Discrete(3)), all exact in float32; the C++ test repeats them.
MINARI04_EPISODES = [
    {
        "observations": np.array(
            [[1.0, 0.0, 1.0, 0.0, 0.5, -0.5], [0.75, 0.25, 1.0, -0.125, 1.5, -2.0],
             [0.5, 0.5, 0.875, -0.25, 2.5, -3.5]],
            dtype=np.float32,
        ),
        "actions": np.array([0, 2], dtype=np.int64),
        "rewards": np.array([-1.0, -1.0]),
        "terminations": np.array([False, False]),
        "truncations": np.array([False, True]),
    },
    {
        "observations": np.array(
            [[0.0, 1.0, 0.0, 1.0, -0.25, 0.25], [0.125, 0.875, 0.25, 0.75, -1.25, 1.25],
             [0.25, 0.75, 0.5, 0.5, -2.25, 2.25], [0.375, 0.625, 0.75, 0.25, -3.25, 3.25]],
            dtype=np.float32,
        ),
        "actions": np.array([1, 1, 2], dtype=np.int64),
        "rewards": np.array([-1.0, -1.0, 0.0]),
        "terminations": np.array([False, False, True]),
        "truncations": np.array([False, False, False]),
    },
]

ACROBOT_BOX = {
    "type": "Box",
    "dtype": "float32",
    "shape": [6],
    "low": [-1.0, -1.0, -1.0, -1.0, -12.566370964050293, -28.274333953857422],
    "high": [1.0, 1.0, 1.0, 1.0, 12.566370964050293, 28.274333953857422],
}

# gymnasium 0.29's EnvSpec.to_json, which Minari 0.4 stored.
ACROBOT_SPEC_029 = (
    '{"id": "Acrobot-v1", "entry_point": "gymnasium.envs.classic_control.acrobot:AcrobotEnv", '
    '"reward_threshold": -100.0, "nondeterministic": false, "max_episode_steps": 500, '
    '"order_enforce": true, "autoreset": false, "disable_env_checker": false, '
    '"apply_api_compatibility": false, "kwargs": {}, "additional_wrappers": [], '
    '"vector_entry_point": null}'
)


def make_minari04(out):
    episodes = MINARI04_EPISODES
    attrs = {
        "dataset_id": "gladius/acrobot-tiny-v0",
        "env_spec": ACROBOT_SPEC_029,
        "observation_space": json.dumps(ACROBOT_BOX),
        "action_space": json.dumps(discrete(3)),
        "total_episodes": np.int64(len(episodes)),
        "total_steps": np.int64(sum(len(ep["actions"]) for ep in episodes)),
        "minari_version": "0.4.3",
        "author": "gladius",
        "algorithm_name": "hand-written",
    }
    write_main_data(out / "minari04-acrobot-tiny" / "data" / "main_data.hdf5", episodes, attrs)


def make_lenient(out):
    episodes = []
    for ep in base_episodes():
        obs64 = ep["observations"].astype(np.float64) + 0.1  # not exact in float32: converted
        episodes.append(
            {
                "observations": obs64,
                "actions": ep["actions"].astype(np.int32),
                "rewards": ep["rewards"].astype(np.float32),
                "terminations": ep["terminations"].astype(np.uint8),
                "truncations": ep["truncations"].astype(np.uint8),
            }
        )
    write_v05(out / "lenient-dtypes", episodes)


# ---------------------------------------------------------------------------------------------
# One defect each. The C++ test names the episode, field and row it expects in the message.


def bad_missing_field(eps):
    del eps[1]["rewards"]
    return eps, {}


def bad_obs_dtype(eps):
    eps[0]["observations"] = eps[0]["observations"].astype(np.int64)
    return eps, {}


def bad_action_dtype(eps):
    eps[1]["actions"] = eps[1]["actions"].astype(np.float32)
    return eps, {}


def bad_flag_dtype(eps):
    eps[2]["terminations"] = eps[2]["terminations"].astype(np.float64)
    return eps, {}


def bad_obs_shape(eps):
    eps[1]["observations"] = eps[1]["observations"][:, :3]
    return eps, {}


def bad_actions_2d(eps):
    eps[0]["actions"] = eps[0]["actions"].reshape(-1, 1)
    return eps, {}


def bad_obs_nan(eps):
    eps[2]["observations"][1, 3] = np.nan
    return eps, {}


def bad_reward_inf(eps):
    eps[0]["rewards"][1] = np.inf
    return eps, {}


def bad_action_range(eps):
    eps[1]["actions"][2] = 5
    return eps, {}


def bad_action_negative(eps):
    eps[2]["actions"][0] = -1
    return eps, {}


def bad_flag_value(eps):
    eps[0]["truncations"] = np.array([0, 2, 0], dtype=np.int8)
    return eps, {}


def bad_obs_rows(eps):
    eps[1]["observations"] = eps[1]["observations"][:-1]  # T rows instead of T + 1
    return eps, {}


def bad_rewards_rows(eps):
    eps[2]["rewards"] = eps[2]["rewards"][:-1]
    return eps, {}


def bad_total_steps_attr(eps):
    eps[1]["total_steps"] = 7
    return eps, {}


def bad_no_episodes(eps):
    return [], {}


def bad_zero_steps(eps):
    return [{
        "observations": np.zeros((1, 4), dtype=np.float32),
        "actions": np.zeros((0,), dtype=np.int64),
        "rewards": np.zeros((0,), dtype=np.float64),
        "terminations": np.zeros((0,), dtype=bool),
        "truncations": np.zeros((0,), dtype=bool),
    }], {}


def bad_discrete_start(eps):
    return eps, {"act_space": discrete(2, start=1)}


def bad_box_2d(eps):
    box = dict(CARTPOLE_BOX, shape=[2, 2], low=[[-1.0, -1.0]] * 2, high=[[1.0, 1.0]] * 2)
    return eps, {"obs_space": box}


def bad_action_space_box(eps):
    box = {"type": "Box", "dtype": "float32", "shape": [1], "low": [-1.0], "high": [1.0]}
    return eps, {"act_space": box}


def bad_total_episodes(eps):
    return eps, {"total_episodes": 4}


BAD_FIXTURES = {name[4:].replace("_", "-"): fn for name, fn in dict(globals()).items()
                if name.startswith("bad_") and callable(fn)}


def make_bad(out):
    for name, mutate in BAD_FIXTURES.items():
        episodes, options = mutate(base_episodes())
        obs_space = options.pop("obs_space", None)
        act_space = options.pop("act_space", None)
        write_v05(out / f"bad-{name}", episodes, obs_space, act_space, **options)
    # No metadata.json and no 0.4 root attributes: the spaces are unknown.
    write_main_data(out / "bad-no-metadata" / "data" / "main_data.hdf5", base_episodes())
    # Not HDF5 at all.
    folder = out / "bad-not-hdf5" / "data"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "main_data.hdf5").write_text("this is not an HDF5 file\n")
    with open(folder / "metadata.json", "w") as f:
        json.dump(metadata([], CARTPOLE_BOX, discrete(2), "gladius/bad-not-hdf5-v0"), f)
    # metadata.json that is not JSON.
    write_v05(out / "bad-metadata-json", base_episodes())
    (out / "bad-metadata-json" / "data" / "metadata.json").write_text('{"total_episodes": 3,')


# ---------------------------------------------------------------------------------------------


def check_gladius_dataset(folder):
    """Reads a dataset written by gladius's save_minari with minari and h5py."""
    import minari

    data_path = pathlib.Path(folder) / "data"
    dataset = minari.MinariDataset(data_path)
    print("minari:", dataset.spec.dataset_id, dataset.observation_space, dataset.action_space,
          "episodes", dataset.total_episodes, "steps", dataset.total_steps)
    if dataset.spec.env_spec is not None:
        print("env_spec:", dataset.spec.env_spec.id)
    for episode in dataset.iterate_episodes():
        assert episode.observations.dtype == np.float32
        assert episode.actions.dtype == np.int64
        assert episode.terminations.dtype == np.bool_
        assert episode.truncations.dtype == np.bool_
        assert len(episode.observations) == len(episode.actions) + 1
    with h5py.File(data_path / "main_data.hdf5", "r") as f:
        for name, group in f.items():
            # h5py maps only its own FALSE/TRUE int8 enum to numpy bool.
            for key in ("terminations", "truncations"):
                assert group[key].dtype == np.bool_, (name, key, group[key].dtype)
            assert group.attrs["total_steps"] == len(group["actions"])
    print("ok")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=DEFAULT_OUT)
    parser.add_argument("--check", metavar="DIR", help="verify a gladius-written dataset")
    args = parser.parse_args()
    if args.check:
        check_gladius_dataset(args.check)
        return 0
    if args.out.exists():
        shutil.rmtree(args.out)
    args.out.mkdir(parents=True)
    make_real_minari(args.out)
    make_minari04(args.out)
    make_lenient(args.out)
    make_bad(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
