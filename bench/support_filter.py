#!/usr/bin/env python3
"""Greedy policies of a trained Q restricted to the actions the dataset takes.

The filter of discrete BCQ (Fujimoto et al. 2019): a behaviour model pi_b(a | s), fitted to the
dataset's (state, action) pairs by cross-entropy, admits in each state only the actions with
pi_b(a | s) >= tau * max_b pi_b(b | s); the policy is argmax Q over the admitted ones. tau = 0 is
the plain greedy policy, tau = 1 the behaviour model's own most likely action. It changes only
how a trained Q is acted on, not what was trained, so one Q can be read at several tau.

    python3 bench/support_filter.py --dataset DATA_DIR --env LunarLander-v3 \
        --checkpoint RUN_OR_FILE [--checkpoint ...] [--replicas 0,1] [--tau 0,0.3,0.6,1] \
        [--episodes 20] [--seed 5000] [--behavior-model FILE.npz] [--steps 5000]

Prints one JSON line per checkpoint, replica and tau: mean and std of the return, mean length,
and the share of steps at which the filter changed the greedy action. The behaviour model (an
MLP of --hidden, numpy in float32, Adam) is fitted once and kept in --behavior-model when
given, so that every checkpoint is read against the same one. Needs numpy, h5py and the
gladius Python package (pip install .), whose Q network and environments are the trainer's own.
"""
import argparse
import json
import pathlib
import sys

import h5py
import numpy as np

from q_against_returns import main_data_file

try:
    import gladius
except ImportError:
    sys.exit("the gladius Python package is not importable: pip install . from the repository")


def read_pairs(data_file):
    """Every (observation, action) pair of the dataset, as float32 and int64 arrays."""
    with h5py.File(data_file, "r") as f:
        names = sorted(f.keys())
        obs = np.concatenate([f[k]["observations"][:-1] for k in names]).astype(np.float32)
        actions = np.concatenate([f[k]["actions"][:] for k in names]).astype(np.int64)
    if len(obs) != len(actions):
        sys.exit(f"{data_file}: {len(obs)} observations but {len(actions)} actions")
    return obs, actions


class BehaviourModel:
    """A ReLU MLP whose softmax over its outputs estimates pi_b(a | s)."""

    def __init__(self, weights, biases):
        self.weights, self.biases = weights, biases

    @staticmethod
    def fit(obs, actions, num_actions, hidden, steps, batch, lr, seed):
        rng = np.random.default_rng(seed)
        sizes = [obs.shape[1], *hidden, num_actions]
        # He initialisation for the ReLU layers, small output weights: pi_b starts near uniform.
        weights = [rng.normal(0, np.sqrt(2.0 / n_in), (n_in, n_out)).astype(np.float32)
                   for n_in, n_out in zip(sizes[:-1], sizes[1:])]
        weights[-1] *= 0.01
        biases = [np.zeros(n, np.float32) for n in sizes[1:]]
        params = weights + biases
        m = [np.zeros_like(p) for p in params]
        v = [np.zeros_like(p) for p in params]
        model = BehaviourModel(weights, biases)
        for t in range(1, steps + 1):
            pick = rng.integers(0, len(obs), batch)
            x, a = obs[pick], actions[pick]
            acts = model._activations(x)
            p = _softmax(acts[-1])
            grad_out = p
            grad_out[np.arange(batch), a] -= 1.0
            grad_out /= batch
            grads_w, grads_b = [None] * len(weights), [None] * len(biases)
            g = grad_out
            for layer in range(len(weights) - 1, -1, -1):
                grads_w[layer] = acts[layer].T @ g
                grads_b[layer] = g.sum(axis=0)
                if layer > 0:
                    g = (g @ weights[layer].T) * (acts[layer] > 0)
            for i, (param, grad) in enumerate(zip(params, grads_w + grads_b)):
                m[i] = 0.9 * m[i] + 0.1 * grad
                v[i] = 0.999 * v[i] + 0.001 * grad * grad
                m_hat, v_hat = m[i] / (1 - 0.9 ** t), v[i] / (1 - 0.999 ** t)
                param -= lr * m_hat / (np.sqrt(v_hat) + 1e-8)
        return model

    def _activations(self, x):
        """The input and every layer's output (post-ReLU for hidden layers, logits last)."""
        acts = [x]
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            z = acts[-1] @ w + b
            acts.append(np.maximum(z, 0) if i < len(self.weights) - 1 else z)
        return acts

    def probabilities(self, obs):
        return _softmax(self._activations(np.asarray(obs, np.float32))[-1].astype(np.float64))

    def save(self, path):
        arrays = {f"w{i}": w for i, w in enumerate(self.weights)}
        arrays.update({f"b{i}": b for i, b in enumerate(self.biases)})
        np.savez(path, **arrays)

    @staticmethod
    def load(path):
        with np.load(path) as f:
            layers = sum(1 for k in f.files if k.startswith("w"))
            return BehaviourModel([f[f"w{i}"] for i in range(layers)],
                                  [f[f"b{i}"] for i in range(layers)])


def _softmax(z):
    e = np.exp(z - z.max(axis=1, keepdims=True))
    return e / e.sum(axis=1, keepdims=True)


def cross_entropy(model, obs, actions):
    p = model.probabilities(obs)
    return float(-np.log(p[np.arange(len(actions)), actions] + 1e-12).mean())


def filtered_actions(q, pi_b, tau):
    """argmax of q over the actions with pi_b >= tau * max pi_b (row-wise), and whether the
    filter changed the plain argmax."""
    admitted = pi_b >= tau * pi_b.max(axis=1, keepdims=True)
    chosen = np.where(admitted, q, -np.inf).argmax(axis=1)
    return chosen, chosen != q.argmax(axis=1)


def run_episodes(model, replica, behaviour, tau, env_id, episodes, seed):
    """`episodes` filtered-greedy episodes stepped side by side, one Q forward per step."""
    envs = [gladius.make_env(env_id) for _ in range(episodes)]
    obs = [env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]
    returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=np.int64)
    running = np.ones(episodes, dtype=bool)
    changed = steps = 0
    while running.any():
        live = np.flatnonzero(running)
        x = np.stack([np.asarray(obs[i], np.float32) for i in live])
        q = np.asarray(model.q(x, replica=replica))
        chosen, differs = filtered_actions(q, behaviour.probabilities(x), tau)
        changed += int(differs.sum())
        steps += len(live)
        for i, a in zip(live, chosen):
            obs[i], r, terminated, truncated, _ = envs[i].step(int(a))
            returns[i] += r
            lengths[i] += 1
            running[i] = not (terminated or truncated)
    return returns, lengths, changed / steps


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dataset", required=True, help="Minari dataset folder (holds data/)")
    p.add_argument("--env", required=True, help="environment id, e.g. LunarLander-v3")
    p.add_argument("--checkpoint", required=True, action="append",
                   help="checkpoint file or run folder (repeat for several)")
    p.add_argument("--replicas", default="0", help="comma-separated replicas of each checkpoint")
    p.add_argument("--tau", default="0,0.3", help="comma-separated thresholds in [0, 1]")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=5000, help="episode i starts from reset(seed + i)")
    p.add_argument("--behavior-model", help="npz file: loaded if present, else fitted and written")
    p.add_argument("--hidden", default="128,128", help="the behaviour model's hidden widths")
    p.add_argument("--steps", type=int, default=5000, help="Adam steps of the behaviour model")
    p.add_argument("--batch", type=int, default=1024)
    p.add_argument("--lr", type=float, default=1e-3)
    args = p.parse_args()
    try:
        taus = [float(t) for t in args.tau.split(",")]
        replicas = [int(r) for r in args.replicas.split(",")]
        hidden = [int(h) for h in args.hidden.split(",")]
    except ValueError as e:
        sys.exit(f"--tau, --replicas and --hidden are comma-separated numbers: {e}")
    if any(not 0.0 <= t <= 1.0 for t in taus):
        sys.exit("--tau: every threshold must lie in [0, 1]")
    if args.episodes < 1 or args.steps < 1 or args.batch < 1 or any(h < 1 for h in hidden):
        sys.exit("--episodes, --steps, --batch and --hidden must be positive")

    obs, actions = read_pairs(main_data_file(args.dataset))
    num_actions = int(actions.max()) + 1
    path = pathlib.Path(args.behavior_model) if args.behavior_model else None
    if path is not None and path.is_file():
        behaviour = BehaviourModel.load(path)
    else:
        behaviour = BehaviourModel.fit(obs, actions, num_actions, hidden, args.steps, args.batch,
                                       args.lr, seed=0)
        if path is not None:
            behaviour.save(path)
    sample = np.random.default_rng(1).choice(len(obs), size=min(100000, len(obs)), replace=False)
    pi_b = behaviour.probabilities(obs[sample])
    print(json.dumps({"behavior_model": str(path) if path else None,
                      "cross_entropy": cross_entropy(behaviour, obs[sample], actions[sample]),
                      "uniform_cross_entropy": float(np.log(num_actions)),
                      "mean_max_probability": float(pi_b.max(axis=1).mean())}))
    for checkpoint in args.checkpoint:
        model = gladius.load(checkpoint)
        for replica in replicas:
            if not 0 <= replica < model.replicas:
                sys.exit(f"{checkpoint}: --replicas {replica}: it holds 0..{model.replicas - 1}")
            for tau in taus:
                returns, lengths, changed = run_episodes(model, replica, behaviour, tau, args.env,
                                                         args.episodes, args.seed)
                print(json.dumps({"checkpoint": checkpoint, "iteration": model.iteration,
                                  "replica": replica, "tau": tau,
                                  "return": float(returns.mean()),
                                  "return_std": float(returns.std()),
                                  "length": float(lengths.mean()), "changed_share": changed}),
                      flush=True)


if __name__ == "__main__":
    main()
