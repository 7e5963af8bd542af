"""gladius.load: a checkpoint's trained network, on numpy arrays and torch tensors."""

import sys
from collections import OrderedDict

import numpy as np

from . import _gladius


def _torch():
    """torch if it is installed (imported on first use), else None."""
    if "torch" in sys.modules:
        return sys.modules["torch"]
    try:
        import torch
    except ImportError:
        return None
    return torch


class Model:
    """The acting network of a checkpoint: Q for Off-GLADIUS and CQL, the policy's logits for
    OptiDICE (what `gladius q` prints and `gladius eval` plays).

    q, value and policy take one observation (obs_dim,) or a batch (N, obs_dim): a numpy array
    (or anything numpy.asarray takes), or a torch tensor. A float32, C-contiguous array or CPU
    tensor is read in place; the result is a numpy array, or for a tensor a tensor on the same
    device sharing the result's memory (a CUDA tensor is copied to the host and back).
    """

    def __init__(self, checkpoint):
        self._core = _gladius.Model(str(checkpoint))

    file = property(lambda self: self._core.file, doc="The checkpoint file read.")
    algo = property(lambda self: self._core.algo)
    iteration = property(lambda self: self._core.iteration)
    replicas = property(lambda self: self._core.replicas)
    obs_dim = property(lambda self: self._core.obs_dim)
    num_actions = property(lambda self: self._core.num_actions)
    hidden = property(lambda self: self._core.hidden)
    lambdas = property(lambda self: self._core.lambdas, doc="Each replica's temperature.")
    network_names = property(lambda self: self._core.network_names)

    def q(self, obs, replica=0):
        """Q(s, .) of one replica: (N, A), or (A,) for one observation."""
        return self._apply(self._core.q, obs, replica)

    def value(self, obs, replica=0):
        """V(s) = lambda * logsumexp(Q(s, .) / lambda): (N,), or a scalar array."""
        return self._apply(self._core.value, obs, replica)

    def policy(self, obs, replica=0):
        """pi(. | s) = softmax(Q(s, .) / lambda): (N, A), or (A,)."""
        return self._apply(self._core.policy, obs, replica)

    support_filters = property(
        lambda self: self._core.support_filters,
        doc="Each replica's behaviour-filter threshold tau (0: acts on every action).")

    def act(self, obs, replica=0, support_filter=None):
        """The greedy action(s), argmax Q with ties to the lowest action, as numpy ints; with
        the behaviour filter (support_filter tau > 0, by default the replica's training value)
        argmax Q over the actions the run's behaviour network gives at least tau times its most
        likely action's probability."""
        tau = -1.0 if support_filter is None else float(support_filter)
        if support_filter is not None and not 0.0 <= tau <= 1.0:
            raise ValueError(f"support_filter must lie in [0, 1], got {support_filter}")
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        actions = self._core.act(np.ascontiguousarray(x.reshape(1, -1) if single else x),
                                 replica, tau)
        return actions[0] if single else actions

    def layers(self, replica=0, network=None):
        """A network's layers of one replica as numpy pairs (W of shape (out, in), b). A network
        trained with layer_norm raises ValueError: its gains and normalisation have no place in
        (W, b) pairs (q(), value(), policy() and act() run it as trained)."""
        return self._core.layers(replica, network or "")

    def state_dict(self, replica=0, network=None):
        """The network in PyTorch's layout: the state_dict of
        torch.nn.Sequential(Linear, ReLU, Linear, ReLU, ..., Linear), keys "0.weight",
        "0.bias", "2.weight", ... with weights of shape (out, in), as torch tensors."""
        torch = _torch()
        if torch is None:
            raise ImportError(
                "state_dict() returns torch tensors, and torch is not installed; install "
                "torch, or use layers() for numpy arrays"
            )
        state = OrderedDict()
        for i, (weight, bias) in enumerate(self.layers(replica, network)):
            state[f"{2 * i}.weight"] = torch.from_dlpack(weight)
            state[f"{2 * i}.bias"] = torch.from_dlpack(bias)
        return state

    def to_torch(self, replica=0, network=None):
        """A torch.nn.Sequential holding the network, giving the same outputs."""
        torch = _torch()
        if torch is None:
            raise ImportError("to_torch() needs torch, which is not installed")
        layers = self.layers(replica, network)
        modules = []
        for i, (weight, _) in enumerate(layers):
            if i > 0:
                modules.append(torch.nn.ReLU())
            modules.append(torch.nn.Linear(weight.shape[1], weight.shape[0]))
        net = torch.nn.Sequential(*modules)
        net.load_state_dict(self.state_dict(replica, network))
        return net

    def __repr__(self):
        return (
            f"Model({self.file!r}, {self.algo}, iteration {self.iteration}, "
            f"{self.replicas} replicas, {self.obs_dim}-{'-'.join(map(str, self.hidden))}"
            f"{'-' if self.hidden else ''}{self.num_actions})"
        )

    def _apply(self, fn, obs, replica):
        torch = sys.modules.get("torch")
        if torch is not None and isinstance(obs, torch.Tensor):
            return self._apply_torch(torch, fn, obs, replica)
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        if single:
            x = x[None, :]
        if x.ndim != 2:
            raise ValueError(
                f"observations must have shape (obs_dim,) or (N, obs_dim), got {x.shape}"
            )
        out = fn(np.ascontiguousarray(x), replica)
        return out[0] if single else out

    @staticmethod
    def _apply_torch(torch, fn, obs, replica):
        device = obs.device
        x = obs.detach()
        if x.dtype != torch.float32:
            x = x.to(torch.float32)
        if device.type != "cpu":
            x = x.cpu()
        single = x.dim() == 1
        if single:
            x = x.unsqueeze(0)
        if x.dim() != 2:
            raise ValueError(
                f"observations must have shape (obs_dim,) or (N, obs_dim), got {tuple(x.shape)}"
            )
        out = torch.from_dlpack(fn(x.contiguous(), replica))
        if single:
            out = out[0]
        return out if device.type == "cpu" else out.to(device)


def load(checkpoint):
    """The networks of a checkpoint file, or of a run folder's latest checkpoint."""
    return Model(checkpoint)
