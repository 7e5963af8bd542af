"""The whole way round with the real packages: a dataset made by minari's DataCollector on
gymnasium's CartPole-v1 (conftest.py), trained by gladius.train on the CPU from the
minari.MinariDataset itself, loaded, and played in gymnasium.make("CartPole-v1")."""

import gymnasium
import numpy as np
import pytest


def play(env, act, episodes, seed):
    returns = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
    return np.array(returns)


def test_trained_policy_plays_gymnasiums_cartpole(trained_run, cartpole):
    assert trained_run.record["dataset"] == cartpole.dataset.spec.data_path
    model = trained_run.load()
    env = gymnasium.make("CartPole-v1")
    env.action_space.seed(0)
    random_policy = play(env, lambda obs: env.action_space.sample(), 20, seed=1000)
    for replica in range(model.replicas):
        greedy = play(env, lambda obs: int(model.act(obs, replica)), 20, seed=1000)
        # The data's behaviour policy returns about 300; uniform random actions about 22.
        # 400 iterations learn most of the way: the greedy policy of Q must balance the pole
        # several times longer than random actions do.
        assert greedy.mean() > 150, (replica, greedy)
        assert greedy.mean() > 5 * random_policy.mean(), (replica, greedy, random_policy)
        # gladius's own evaluation of the same policy in the C++ port agrees in distribution.
        cpp_return = trained_run.metrics["eval_return"][-1, replica]
        assert abs(greedy.mean() - cpp_return) < 0.5 * max(greedy.mean(), cpp_return)


def test_the_torch_network_plays_the_same_actions(trained_run):
    torch = pytest.importorskip(
        "torch", reason="torch is not installed: the PyTorch half of the round trip needs it"
    )
    model = trained_run.load()
    net = model.to_torch(replica=0)
    env = gymnasium.make("CartPole-v1")
    visited = []

    def act(obs):
        visited.append(obs)
        with torch.no_grad():
            return int(torch.argmax(net(torch.from_dlpack(obs[None, :]))[0]))

    returns = play(env, act, 5, seed=2000)
    assert returns.mean() > 150
    states = np.stack(visited)
    q = model.q(states)
    with torch.no_grad():
        q_torch = np.from_dlpack(net(torch.from_dlpack(states)))
    # Where the two actions' values are not within rounding of each other, both pick the same.
    clear = np.abs(q[:, 0] - q[:, 1]) > 1e-4
    assert clear.mean() > 0.9
    np.testing.assert_array_equal(np.argmax(q_torch, 1)[clear], np.argmax(q, 1)[clear])
