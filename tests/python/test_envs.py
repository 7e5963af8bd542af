"""gladius.make_env: Gymnasium's API over the C++ environments, checked by Gymnasium's own
env_checker, with Gymnasium's spaces, and stepping as gymnasium.make(...) steps from a set
state."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gladius

IDS = ["CartPole-v1", "Acrobot-v1", "LunarLander-v3"]


def checker_warnings(env, skip_render_check=False):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=skip_render_check)
    return sorted(str(w.message) for w in caught)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_env_checker_passes(env_id):
    env = gladius.make_env(env_id)
    assert isinstance(env, gymnasium.Env)
    found = checker_warnings(env)
    if env_id == "LunarLander-v3":
        assert found == []  # Gymnasium's own needs Box2D for Python, not installed here
    else:
        # What the checker says of Gymnasium's own environment (CartPole's unbounded
        # velocities), and nothing more. (Gymnasium's render check needs pygame.)
        assert found == checker_warnings(gymnasium.make(env_id).unwrapped, True)


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Acrobot-v1"])
def test_spaces_are_gymnasiums(env_id):
    ours = gladius.make_env(env_id)
    theirs = gymnasium.make(env_id)
    assert isinstance(ours.observation_space, gymnasium.spaces.Box)
    assert ours.observation_space == theirs.observation_space
    np.testing.assert_array_equal(ours.observation_space.low, theirs.observation_space.low)
    np.testing.assert_array_equal(ours.observation_space.high, theirs.observation_space.high)
    assert ours.action_space == theirs.action_space


def test_lunar_lander_spaces():
    env = gladius.make_env("LunarLander-v3")
    assert env.observation_space.shape == (8,)
    assert env.observation_space.dtype == np.float32
    assert env.action_space == gymnasium.spaces.Discrete(4)
    # Legs touch or not: the last two observations are 0 or 1.
    np.testing.assert_array_equal(env.observation_space.high[6:], [1, 1])


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Acrobot-v1"])
def test_steps_like_gymnasium_from_the_same_state(env_id):
    """Gymnasium's own environment and gladius's, put in the same state, step to the same
    float32 observations, rewards and flags until the episode ends."""
    theirs = gymnasium.make(env_id)
    ours = gladius.make_env(env_id)
    rng = np.random.default_rng(7)
    for episode in range(3):
        theirs.reset(seed=episode)
        ours.reset(seed=episode)
        start = rng.uniform(-0.05, 0.05, size=4)
        theirs.unwrapped.state = start.copy()
        ours.state = start
        steps = 0
        while True:
            action = int(rng.integers(theirs.action_space.n))
            o1, r1, term1, trunc1, _ = theirs.step(action)
            o2, r2, term2, trunc2, _ = ours.step(action)
            steps += 1
            assert o2.dtype == np.float32
            np.testing.assert_array_equal(o2, o1, err_msg=f"{env_id} step {steps}")
            assert (r2, term2, trunc2) == (r1, term1, trunc1)
            if term1 or trunc1:
                break
        assert steps > 5


@pytest.mark.parametrize("env_id", IDS)
def test_seeding(env_id):
    env = gladius.make_env(env_id)
    first, info = env.reset(seed=11)
    assert info == {}
    assert first in env.observation_space
    np.testing.assert_array_equal(env.reset(seed=11)[0], first)
    assert not np.array_equal(env.reset(seed=12)[0], first)
    # Without a seed the stream continues: not the seeded start again.
    assert not np.array_equal(env.reset()[0], first)
    # A fresh environment's first unseeded reset draws its seed.
    starts = {tuple(gladius.make_env(env_id).reset()[0]) for _ in range(4)}
    assert len(starts) > 1


def test_time_limit_truncates():
    env = gladius.make_env("Acrobot-v1")
    env.reset(seed=0)
    for step in range(1, 501):
        _, reward, terminated, truncated, _ = env.step(1)  # no torque never swings up
        assert reward == -1.0 and not terminated
        assert truncated == (step == 500)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(1)


def test_refusals():
    env = gladius.make_env("CartPole-v1")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)  # before the first reset
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not in Discrete"):
        env.step(2)
    with pytest.raises(ValueError, match="not in Discrete"):
        env.step(0.5)
    with pytest.raises(ValueError, match="unknown environment 'Pendulum-v1'"):
        gladius.make_env("Pendulum-v1")
    with pytest.raises(ValueError, match="do not render"):
        gladius.envs.GladiusEnv("CartPole-v1", render_mode="human")
    lander = gladius.make_env("LunarLander-v3")
    lander.reset(seed=0)
    with pytest.raises(RuntimeError):
        lander.state  # noqa: B018 - LunarLander has no settable physical state


def test_registered_with_gymnasium():
    env = gymnasium.make("gladius/CartPole-v1")
    obs, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs, gladius.make_env("CartPole-v1").reset(seed=3)[0])
    assert env.spec.id == "gladius/CartPole-v1"
