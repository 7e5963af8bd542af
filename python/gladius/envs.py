"""gladius.make_env: the C++ environments behind Gymnasium's API."""

import numpy as np

from . import _gladius

try:
    import gymnasium
    from gymnasium import spaces
except ImportError:  # make_env says what to install
    gymnasium = None


def _require_gymnasium():
    if gymnasium is None:
        raise ImportError("gladius.make_env needs gymnasium: pip install gymnasium")


if gymnasium is not None:

    class GladiusEnv(gymnasium.Env):
        """A gladius environment (CartPole-v1, Acrobot-v1, LunarLander-v3, the C++ ports of
        Gymnasium's) as a gymnasium.Env.

        The time limit is the environment's own (Gymnasium's TimeLimit: truncated on the step
        that reaches it). reset(seed=s) makes the episode a pure function of s; its stream is
        gladius's, not numpy's, so a seed starts elsewhere than in gymnasium.make(id), from
        the same distribution. reset() without a seed continues the stream; the first reset
        without one draws its seed from self.np_random, as Gymnasium seeds from entropy.
        """

        metadata = {"render_modes": []}

        def __init__(self, env_id, render_mode=None):
            if render_mode is not None:
                raise ValueError(f"{env_id}: gladius environments do not render")
            self._env = _gladius.Env(env_id)
            low, high = _gladius.observation_bounds(env_id)
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
            self.action_space = spaces.Discrete(self._env.num_actions)
            self.render_mode = None
            self._started = False

        @property
        def env_id(self):
            return self._env.id

        @property
        def max_episode_steps(self):
            return self._env.max_episode_steps

        @property
        def state(self):
            """The physical state in Gymnasium's layout (CartPole, Acrobot)."""
            return np.asarray(self._env.state, dtype=np.float64)

        @state.setter
        def state(self, value):
            self._env.state = [float(v) for v in np.asarray(value, dtype=np.float64).ravel()]

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            if seed is not None:
                obs = self._env.reset(int(seed))
            elif not self._started:
                obs = self._env.reset(int(self.np_random.integers(0, 2**63)))
            else:
                obs = self._env.reset(None)
            self._started = True
            return obs, {}

        def step(self, action):
            if not self.action_space.contains(action):
                raise ValueError(f"{self.env_id}: action {action!r} is not in {self.action_space}")
            obs, reward, terminated, truncated = self._env.step(int(action))
            return obs, float(reward), bool(terminated), bool(truncated), {}

        def render(self):
            return None

        def __repr__(self):
            return f"GladiusEnv({self.env_id!r})"

else:
    GladiusEnv = None


def _registered_id(env_id):
    return f"gladius/{env_id}"


def _register():
    """Each environment in Gymnasium's registry as gladius/<id>, so that
    gymnasium.make("gladius/CartPole-v1") works and make_env's environments carry a spec."""
    for env_id in _gladius.known_env_ids():
        if _registered_id(env_id) not in gymnasium.registry:
            # The time limit is the environment's own: no TimeLimit wrapper on top.
            gymnasium.register(
                id=_registered_id(env_id),
                entry_point="gladius.envs:GladiusEnv",
                kwargs={"env_id": env_id},
                max_episode_steps=None,
            )


def make_env(env_id):
    """The C++ environment `env_id` as a gymnasium.Env (GladiusEnv), unwrapped."""
    _require_gymnasium()
    env = GladiusEnv(env_id)
    env.spec = gymnasium.spec(_registered_id(env_id))
    return env


if gymnasium is not None:
    _register()
