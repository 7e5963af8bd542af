"""gladius: Off-GLADIUS offline reinforcement learning, from Python.

    import gladius
    run = gladius.train("cartpole/medium-v0", env="CartPole-v1", backend="cpu", iters=5000)
    model = run.load()                 # or gladius.load(run.dir)
    q = model.q(observations)          # numpy in, numpy out; torch tensors in, torch out
    net = model.to_torch()             # torch.nn.Sequential with the same Q values
    env = gladius.make_env("CartPole-v1")   # a gymnasium.Env over the C++ environment

The package wraps the C++ library (the extension module gladius._gladius): training runs the
same code as `gladius train`, with the GIL released, and Ctrl-C stops it with a checkpoint.
"""

from ._gladius import __version__, cuda_available, known_env_ids
from .datasets import dataset_path
from .envs import GladiusEnv, make_env
from .model import Model, load
from .training import Run, resume, train, train_keys

__all__ = [
    "GladiusEnv",
    "Model",
    "Run",
    "__version__",
    "cuda_available",
    "dataset_path",
    "known_env_ids",
    "load",
    "make_env",
    "resume",
    "train",
    "train_keys",
]
