"""A dataset written by `gladius collect --dataset-id` is one the real minari package reads as its
own, and gladius reads one that minari wrote, by id.

The gladius driver is found as tests/python/cli_runner.py says.
"""

import json
import os
import pathlib
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

from cli_runner import gladius


@pytest.fixture()
def datasets(tmp_path, monkeypatch):
    """A fresh MINARI_DATASETS_PATH, for minari in this process and for gladius."""
    root = tmp_path / "minari-datasets"
    root.mkdir()
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def collect(env_id, dataset_id, seed=3, *extra):
    return gladius(
        "collect", "--env", env_id, "--behavior", "heuristic:0.3", "--transitions", 600,
        "--random-transitions", 400, "--seed", seed, "--dataset-id", dataset_id, *extra,
        env=dict(os.environ),
    )


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Acrobot-v1"])
def test_load_dataset_sees_the_environments_spaces(datasets, env_id):
    import minari

    dataset_id = f"gladius/{env_id.split('-')[0].lower()}/compat-v0"
    collect(env_id, dataset_id)
    dataset = minari.load_dataset(dataset_id)
    env = gym.make(env_id)
    assert dataset.observation_space == env.observation_space
    assert dataset.action_space == env.action_space
    assert dataset.observation_space.dtype == np.float32
    assert dataset.total_steps == 1000
    assert dataset.spec.dataset_id == dataset_id
    # The environment the data came from can be made again from the dataset.
    recovered = dataset.recover_environment()
    assert recovered.spec.id == env_id
    assert recovered.observation_space == env.observation_space


def test_episodes_iterate_with_seeds_and_infos(datasets):
    import minari

    dataset_id = "gladius/cartpole/episodes-v0"
    collect("CartPole-v1", dataset_id, 11)
    dataset = minari.load_dataset(dataset_id)
    steps = 0
    count = 0
    for episode in dataset.iterate_episodes():
        t = len(episode.actions)
        assert episode.observations.shape == (t + 1, 4)
        assert episode.observations.dtype == np.float32
        assert episode.actions.dtype == np.int64
        assert episode.rewards.shape == (t,)
        assert episode.terminations.dtype == np.bool_
        assert bool(episode.terminations[-1]) or bool(episode.truncations[-1])
        assert episode.infos == {}
        for obs in episode.observations:
            assert dataset.observation_space.contains(obs)
        steps += t
        count += 1
    assert steps == 1000
    assert count == dataset.total_episodes
    # Episode k was reset with seed 11 + k, the random part continuing the numbering.
    seeds = [m["seed"] for m in dataset.storage.get_episode_metadata(range(count))]
    assert seeds == [11 + k for k in range(count)]
    # Sampling, as an offline-RL user would.
    assert len(dataset.sample_episodes(3)) == 3


def test_metadata_is_what_minari_writes(datasets):
    import minari

    dataset_id = "gladius/cartpole/meta-v0"
    collect("CartPole-v1", dataset_id, 0, "--author", "Ada", "--author-email", "ada@example.invalid",
            "--code-permalink", "https://example.invalid/gladius")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a misconfigured dataset is only a warning in minari
        local = minari.list_local_datasets()
    assert dataset_id in local
    meta = local[dataset_id]
    assert meta["minari_version"] in minari.supported_dataset_versions
    assert meta["author"] == ["Ada"]
    assert meta["author_email"] == ["ada@example.invalid"]
    assert meta["code_permalink"] == "https://example.invalid/gladius"
    assert "heuristic" in meta["algorithm_name"]
    assert "CartPole-v1" in meta["description"]
    assert meta["total_episodes"] == minari.load_dataset(dataset_id).total_episodes
    # The namespaces are there as minari.create_namespace leaves them.
    assert "gladius" in minari.namespace.list_local_namespaces()
    assert "gladius/cartpole" in minari.namespace.list_local_namespaces()
    # metadata.json is Python's json.dump of Minari's keys, in Minari's order.
    text = (datasets / dataset_id / "data" / "metadata.json").read_text()
    order = list(json.loads(text))
    minari_keys = ["total_episodes", "total_steps", "data_format", "jpeg_encoding",
                   "observation_space", "action_space", "env_spec", "dataset_id",
                   "code_permalink", "author", "author_email", "algorithm_name", "description",
                   "minari_version", "dataset_size"]
    assert order[: len(minari_keys)] == minari_keys
    assert text == json.dumps(json.loads(text))


def test_minari_show_describes_it(datasets):
    dataset_id = "gladius/cartpole/show-v0"
    collect("CartPole-v1", dataset_id, 0, "--author", "Ada")
    shown = subprocess.run([sys.executable, "-m", "minari.cli", "show", dataset_id],
                           capture_output=True, text=True, env=dict(os.environ), timeout=300,
                           check=False)
    assert shown.returncode == 0, shown.stderr
    out = shown.stdout
    assert dataset_id in out
    assert "Total Steps" in out and "1000" in out
    assert "Ada" in out
    assert "Discrete(2)" in out
    assert "(supported)" in out


def test_gladius_trains_on_a_dataset_minari_wrote_by_id(datasets, tmp_path):
    import minari
    from minari.data_collector import EpisodeBuffer

    env = gym.make("CartPole-v1")
    buffers = []
    for k in range(4):
        obs, _ = env.reset(seed=k)
        observations, actions, rewards, terms, truncs = [obs], [], [], [], []
        for t in range(30):
            action = int(env.action_space.sample())
            obs, reward, terminated, truncated, _ = env.step(action)
            observations.append(obs)
            actions.append(action)
            rewards.append(reward)
            terms.append(terminated)
            truncs.append(truncated or (t == 29 and not terminated))
            if terminated:
                break
        buffers.append(EpisodeBuffer(id=None, seed=k, observations=np.array(observations),
                                     actions=np.array(actions), rewards=np.array(rewards),
                                     terminations=np.array(terms), truncations=np.array(truncs),
                                     infos={}))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        minari.create_dataset_from_buffers("tests/cartpole/random-v0", buffers, env="CartPole-v1",
                                           algorithm_name="random")
    run = tmp_path / "run"
    gladius("train", "--dataset", "tests/cartpole/random-v0", "--out", run, "--iters", 4,
            "--log-every", 2, "--hidden", 8, "--batch", 16, env=dict(os.environ))
    record = json.loads((run / "run.json").read_text())
    assert record["dataset"] == "tests/cartpole/random-v0"
    assert pathlib.Path(record["run"]["dataset"]) == datasets / "tests/cartpole/random-v0"
    # A missing id is refused naming both places looked in.
    missing = gladius("train", "--dataset", "tests/cartpole/absent-v0", "--out", tmp_path / "x",
                      env=dict(os.environ), check=False)
    assert missing.returncode != 0
    assert "is not a file or folder" in missing.stderr
    assert str(datasets / "tests/cartpole/absent-v0" / "data") in missing.stderr


def test_dict_and_discrete_observations_are_refused_with_how_to_flatten(datasets, tmp_path):
    import minari
    from minari.data_collector import EpisodeBuffer

    cases = {
        "Discrete": gym.spaces.Discrete(5),
        "Dict": gym.spaces.Dict({"pos": gym.spaces.Box(-1, 1, (2,), np.float32),
                                 "cell": gym.spaces.Discrete(3)}),
    }
    for name, space in cases.items():
        space.seed(0)
        samples = [space.sample() for _ in range(4)]
        if name == "Dict":
            observations = {key: np.array([s[key] for s in samples]) for key in space.spaces}
        else:
            observations = np.array(samples)
        buffer = EpisodeBuffer(id=None, observations=observations, actions=np.array([0, 1, 0]),
                               rewards=np.zeros(3), terminations=np.array([False, False, True]),
                               truncations=np.zeros(3, bool), infos={})
        dataset_id = f"tests/{name.lower()}-v0"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            minari.create_dataset_from_buffers(dataset_id, [buffer], observation_space=space,
                                               action_space=gym.spaces.Discrete(2))
        result = gladius("train", "--dataset", dataset_id, "--out", tmp_path / name,
                         env=dict(os.environ), check=False)
        assert result.returncode != 0
        assert f"is a {name}" in result.stderr
        assert "gymnasium.spaces.flatten" in result.stderr
        if name == "Discrete":
            assert "one-hot" in result.stderr
