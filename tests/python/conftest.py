"""Fixtures of the Python package's tests (docs/DESIGN.md section 14).

The datasets are made the way a user makes them: minari's own DataCollector stepping
gymnasium's own CartPole-v1. `gladius` is imported from the installed package, or from a build
tree through PYTHONPATH (.ci/run); the driver, for comparisons with `gladius q`, is GLADIUS_CLI
or `gladius` on PATH (pip install . puts it there).
"""

import os
from types import SimpleNamespace

import numpy as np
import pytest

from cli_runner import gladius_path

CARTPOLE_ID = "cartpole/noisy-controller-v0"


def collect_cartpole(dataset_id, episodes, random_action_prob=0.3, seed=0):
    """A CartPole-v1 dataset from a noisy pole-heading controller, through minari.DataCollector.

    Call with MINARI_DATASETS_PATH pointing where the dataset should go.
    """
    import gymnasium
    import minari

    env = minari.DataCollector(gymnasium.make("CartPole-v1"), data_format="hdf5")
    rng = np.random.default_rng(seed)
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed * 100_000 + episode)
        done = False
        while not done:
            if rng.random() < random_action_prob:
                action = int(rng.integers(2))
            else:
                action = int(obs[2] + 0.5 * obs[3] > 0)  # push towards where the pole falls
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    dataset = env.create_dataset(
        dataset_id=dataset_id,
        eval_env="CartPole-v1",
        algorithm_name="noisy pole-heading controller",
        author="gladius tests",
        author_email="tests@gladius.invalid",
        code_permalink="tests/python/conftest.py",
        description="CartPole-v1, a pole-heading controller with random actions",
        ref_min_score=9.0,
        ref_max_score=500.0,
    )
    env.close()
    return dataset


@pytest.fixture(scope="session")
def cartpole(tmp_path_factory):
    """A small Minari dataset: its root folder, id, MinariDataset and data path."""
    root = tmp_path_factory.mktemp("minari-datasets")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        dataset = collect_cartpole(CARTPOLE_ID, episodes=40)
    return SimpleNamespace(
        root=root, id=CARTPOLE_ID, dataset=dataset, path=dataset.spec.data_path,
        steps=dataset.total_steps,
    )


# A network and batch small enough that a few hundred iterations take seconds on 2 cores.
SMALL = dict(hidden=[64, 64], batch=256, log_every=100)
TINY = dict(hidden=[16], batch=32, xi_steps=1)


@pytest.fixture(scope="session")
def trained_run(cartpole, tmp_path_factory):
    """400 iterations of Off-GLADIUS, two replicas, evaluated in the C++ CartPole every 100."""
    import gladius

    out = tmp_path_factory.mktemp("trained-run")
    return gladius.train(
        cartpole.dataset, env="CartPole-v1", backend="cpu", seeds=2, out=out, force=True,
        iters=400, eval_every=100, verbose=False, **SMALL,
    )


@pytest.fixture(scope="session")
def gladius_cli():
    path = gladius_path()
    if not os.access(path, os.X_OK):
        pytest.fail(f"the gladius driver is needed to compare with its output: none at {path}; "
                    "set GLADIUS_CLI to it, or put `gladius` on PATH (pip install . does)")
    return path
