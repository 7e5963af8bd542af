#!/usr/bin/env python3
"""Plain PyTorch Off-GLADIUS training (paper Algorithm 1) on a Minari dataset, many seeds at once.

An independent reference for gladius: the same algorithm, initialisation and defaults, written
as directly as PyTorch allows, so that the share of seeds whose Q inflates and the learning
curves can be compared with gladius's in distribution (bench/compare_inflation.py). It trains on
the same dataset files gladius reads; the random streams are torch's, so no run matches a
gladius run number for number, only in distribution.

One iteration:
  xi_steps times: fresh uniform batch (with replacement); Q frozen;
                  D = mean (m V(s') - xi(s)[a])^2; Adam step on xi.
  once:           fresh batch; xi frozen; delta = r + gamma m V(s') - Q(s)[a],
                  e = m V(s') - xi(s)[a]; L = mean [rho(delta) - beta gamma^2 rho(e)], the
                  gradient reaching Q through Q(s)[a] and V(s') (full residual gradient, no
                  target network); Adam step on Q.
  V(s) = lam logsumexp(Q(s,.) / lam); m = 1 - terminated (a truncation still bootstraps).
S seeds train as one computation: every weight is stacked over seeds, (S, in, out), and each
layer is one torch.baddbmm. Seed k's networks, batches and updates do not depend on the other
seeds, so a seed trained in a group gives the numbers it gives alone (the self-test checks it).

Usage
-----
    python3 bench/pytorch_training_reference.py --dataset DIR --seeds 10 --out ref.csv
        [--device cpu|cuda] [--iters N] [--log-every N] [--seed FIRST]
        [--eval-every N --eval-episodes E]
        [--debias-weight B] [--huber K] [--abs-residual] [--debias-cap C] [--grad-clip C]
        [--weight-decay W] [--lr-decay K]
        [--xi-steps N --lr-q X --lr-xi X --lam X --batch N --gamma X --hidden 128,128]
    python3 bench/pytorch_training_reference.py --self-test

DIR is a Minari dataset folder, its data/ folder or its data/main_data.hdf5. The environment
(which picks the paper's Appendix B.2 defaults and the evaluation environment) comes from the
dataset's metadata (metadata.json, or the root attributes of a Minari 0.4 file), or --env.
Seeds are FIRST .. FIRST + N - 1, as gladius's --seed/--seeds. Options not given take
gladius's defaults; the stabilisers (--debias-weight .. --lr-decay) are off by default, which
is the paper's algorithm.

The CSV (written to OUT.partial, renamed to OUT when training ends) has one row per seed every
--log-every iterations, at the last iteration and at every evaluation: iteration, seed,
descent_loss,
ascent_loss, mean_q (batch mean of Q(s)[a] on the descent batch), td_term (mean rho(delta)),
debias_term (mean gamma^2 rho(e)), xi_rms (sqrt of mean e^2 on the descent batch), max_abs_q
(largest |Q(s, b)| on any descent batch of the interval), negative_rows (share of descent rows
whose rho(delta) - beta gamma^2 rho(e) is negative, before any absolute value), elapsed_s and
eval_return. As in gladius's metrics, the losses and means average the iterations since the
previous row.
With --eval-every N, every N iterations each seed's greedy policy (argmax Q) plays
--eval-episodes episodes in gymnasium.make(env), episode i from reset(seed=i), and eval_return is
their mean return; this needs gymnasium: without it training goes on and eval_return stays
empty.

--self-test checks, in float64 on a tiny network: the batched first descent gradient (after
the first iteration's xi steps) against central differences of the loss written row by row in
numpy, for the paper's loss, beta 0, Huber and the absolute residual; that the same check
catches a gradient that skips V(s'); and that 3 seeds trained together, every option on, give
the parameters and metrics each gives trained alone. It exits non-zero if any check fails.

Compare with gladius:
    gladius train --dataset DIR --seeds 10 --out gl
    python3 bench/pytorch_training_reference.py --dataset DIR --seeds 10 --out ref.csv
    python3 bench/compare_inflation.py gl/metrics.csv ref.csv
"""
import argparse
import csv
import itertools
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

# env: (iterations, xi_steps, lr_q, lr_xi, lam), paper Appendix B.2, as gladius's defaults.
PAPER_DEFAULTS = {
    "CartPole-v1": (20000, 5, 3e-4, 3e-3, 1.0),
    "Acrobot-v1": (30000, 5, 3e-4, 3e-4, 0.1),
    "LunarLander-v3": (50000, 10, 3e-4, 3e-3, 0.1),
}
# gladius's defaults for a dataset of another environment.
GENERIC_DEFAULTS = (20000, 5, 3e-4, 3e-3, 1.0)
ADAM_BETAS, ADAM_EPS = (0.9, 0.999), 1e-8
CSV_COLUMNS = ["iteration", "seed", "descent_loss", "ascent_loss", "mean_q", "td_term",
               "debias_term", "xi_rms", "max_abs_q", "negative_rows", "elapsed_s", "eval_return"]


def fail(message):
    sys.exit(f"pytorch_training_reference.py: {message}")


# ---------------------------------------------------------------------------------------------
# Dataset


class Transitions:
    """The dataset's transitions as flat arrays: s, a, r, s', m = 1 - terminated."""

    def __init__(self, obs, actions, rewards, next_obs, masks, num_actions, env_id):
        self.obs, self.actions, self.rewards = obs, actions, rewards
        self.next_obs, self.masks = next_obs, masks
        self.num_actions, self.env_id = num_actions, env_id

    def __len__(self):
        return len(self.actions)

    @property
    def obs_dim(self):
        return self.obs.shape[1]


def locate_hdf5(path):
    p = Path(path)
    if not p.exists():
        fail(f"{p}: does not exist; pass a Minari dataset folder, its data/ folder or its "
             "data/main_data.hdf5")
    if p.is_dir():
        for d in (p, p / "data"):
            if (d / "main_data.hdf5").is_file():
                return d / "main_data.hdf5"
        fail(f"{p}: holds no main_data.hdf5 (looked in it and in its data/ folder)")
    return p


def env_id_from_spec(spec):
    """Minari stores env_spec as a JSON string (0.5), sometimes a bare id; None when absent."""
    if spec is None:
        return None
    if isinstance(spec, bytes):
        spec = spec.decode()
    if isinstance(spec, dict):
        return spec.get("id")
    try:
        parsed = json.loads(spec.replace("Infinity", "1e999"))
    except ValueError:
        return spec or None
    if isinstance(parsed, dict):
        return parsed.get("id")
    return parsed if isinstance(parsed, str) else None


def read_metadata(hdf5_path, root_attrs):
    """(env_id or None, num_actions or None) from metadata.json (Minari 0.5) or root attrs (0.4)."""
    meta_path = hdf5_path.parent / "metadata.json"
    if meta_path.is_file():
        try:
            # Minari's JSON may hold Infinity for unbounded boxes; json reads it.
            meta = json.loads(meta_path.read_text())
        except ValueError as e:
            fail(f"{meta_path}: not valid JSON ({e})")
    else:
        meta = {k: root_attrs[k] for k in ("env_spec", "action_space") if k in root_attrs}
    num_actions = None
    space = meta.get("action_space")
    if space is not None:
        if isinstance(space, bytes):
            space = space.decode()
        space = json.loads(space) if isinstance(space, str) else space
        if space.get("type") != "Discrete":
            fail(f"{hdf5_path}: the action space is {space.get('type')}; Off-GLADIUS here needs "
                 "Discrete actions")
        num_actions = int(space["n"])
    return env_id_from_spec(meta.get("env_spec")), num_actions


def load_minari(path):
    import h5py

    hdf5_path = locate_hdf5(path)
    try:
        f = h5py.File(hdf5_path, "r")
    except OSError as e:
        fail(f"{hdf5_path}: cannot be opened as HDF5 ({e})")
    with f:
        env_id, num_actions = read_metadata(hdf5_path, dict(f.attrs))
        names = sorted((k for k in f if k.startswith("episode_")),
                       key=lambda k: int(k[len("episode_"):]))
        if not names:
            fail(f"{hdf5_path}: holds no episode_<i> groups; there is nothing to train on")
        parts = {k: [] for k in ("obs", "next_obs", "actions", "rewards", "masks")}
        for name in names:
            g = f[name]
            try:
                obs = np.asarray(g["observations"], dtype=np.float32)
                act = np.asarray(g["actions"], dtype=np.int64).reshape(-1)
                rew = np.asarray(g["rewards"], dtype=np.float32).reshape(-1)
                term = np.asarray(g["terminations"]).astype(bool).reshape(-1)
            except KeyError as e:
                fail(f"{hdf5_path}: {name} lacks a dataset ({e}); a Minari episode has "
                     "observations, actions, rewards, terminations and truncations")
            t = len(act)
            if obs.ndim != 2 or len(obs) != t + 1 or len(rew) != t or len(term) != t:
                fail(f"{hdf5_path}: {name}: observations must have T + 1 rows and rewards/"
                     f"terminations T for T = {t} actions (found {obs.shape}, {rew.shape}, "
                     f"{term.shape}); observations must be a Box (a 2-D array)")
            parts["obs"].append(obs[:-1])
            parts["next_obs"].append(obs[1:])
            parts["actions"].append(act)
            parts["rewards"].append(rew)
            parts["masks"].append(1.0 - term.astype(np.float32))
    data = {k: np.concatenate(v) for k, v in parts.items()}
    if len(data["actions"]) == 0:
        fail(f"{hdf5_path}: the episodes hold no steps; there is nothing to train on")
    if num_actions is None:
        num_actions = int(data["actions"].max()) + 1
    if data["actions"].min() < 0 or data["actions"].max() >= num_actions:
        fail(f"{hdf5_path}: actions lie in [{data['actions'].min()}, {data['actions'].max()}], "
             f"outside [0, {num_actions}) of the action space")
    for k in ("obs", "next_obs", "rewards"):
        if not np.isfinite(data[k]).all():
            fail(f"{hdf5_path}: {k} holds a non-finite value")
    return Transitions(data["obs"], data["actions"], data["rewards"], data["next_obs"],
                       data["masks"], num_actions, env_id)


# ---------------------------------------------------------------------------------------------
# Networks stacked over seeds


def orthogonal(rows, cols, gain, generator):
    """torch.nn.init.orthogonal_ of a (rows, cols) float64 matrix drawn from `generator`, written
    out (its steps: a normal matrix, its QR, the signs of R's diagonal) so that PyTorch releases
    whose orthogonal_ takes no generator (before 2.0, e.g. Debian's python3-torch) run too."""
    flat = torch.empty(rows, cols, dtype=torch.float64).normal_(0, 1, generator=generator)
    if rows < cols:
        flat = flat.t()
    q, r = torch.linalg.qr(flat)
    q = q * torch.diagonal(r, 0).sign()
    if rows < cols:
        q = q.t()
    return q.contiguous() * gain


def init_stacked_mlp(seeds, sizes, gain, stream, dtype, device):
    """[W0, b0, W1, b1, ...], W_l (S, in, out), b_l (S, 1, out): orthogonal W (gain), zero b.

    Each seed's weights come from its own generator (3 seed + stream; Q uses stream 0, xi 1 and
    batch sampling 2), on the CPU, so they depend neither on the device nor on which other
    seeds train alongside.
    """
    params = [[] for _ in range(2 * (len(sizes) - 1))]
    for seed in seeds:
        g = torch.Generator().manual_seed(int(seed) * 3 + stream)
        for layer, (fan_in, fan_out) in enumerate(itertools.pairwise(sizes)):
            w = orthogonal(fan_out, fan_in, gain, g)  # nn.Linear's (out, in)
            params[2 * layer].append(w.t())
            params[2 * layer + 1].append(torch.zeros(1, fan_out, dtype=torch.float64))
    return [torch.stack(p).to(dtype=dtype, device=device).requires_grad_() for p in params]


def mlp_forward(params, x):
    """x (S, B, in) -> (S, B, out); ReLU between layers, none after the last."""
    layers = len(params) // 2
    for i in range(layers):
        x = torch.baddbmm(params[2 * i + 1], x, params[2 * i])
        if i + 1 < layers:
            x = torch.relu(x)
    return x


def soft_value(q, lam):
    return lam * torch.logsumexp(q / lam, dim=-1)


def rho(x, kappa):
    """x^2, or the Huber-like 2 kappa |x| - kappa^2 beyond |x| > kappa when kappa > 0."""
    if kappa <= 0:
        return x * x
    ax = x.abs()
    return torch.where(ax <= kappa, x * x, 2 * kappa * ax - kappa * kappa)


def pick(values, actions):
    return values.gather(-1, actions.unsqueeze(-1)).squeeze(-1)


# ---------------------------------------------------------------------------------------------
# Training


class Hyper:
    def __init__(self, **kw):
        self.gamma, self.batch, self.xi_steps = 0.99, 1024, 5
        self.lr_q, self.lr_xi, self.lam = 3e-4, 3e-3, 1.0
        self.hidden = [128, 128]
        self.debias_weight, self.huber, self.abs_residual = 1.0, 0.0, False
        self.debias_cap = 0.0
        self.grad_clip, self.weight_decay, self.lr_decay = 0.0, 0.0, 0.0
        self.detach_next_value = False  # only the self-test's deliberately wrong variant
        for k, v in kw.items():
            if not hasattr(self, k):
                raise TypeError(f"unknown hyper-parameter {k}")
            setattr(self, k, v)


def descent_rows(hp, q_s, q_next, xi_s, a, r, m):
    """Per-row loss and its parts, (S, B) each; q_next carries the gradient unless detached."""
    v_next = soft_value(q_next, hp.lam)
    if hp.detach_next_value:
        v_next = v_next.detach()
    delta = r + hp.gamma * m * v_next - pick(q_s, a)
    e = m * v_next - pick(xi_s, a)
    td = rho(delta, hp.huber)
    debias = hp.gamma**2 * rho(e, hp.huber)
    row = td - hp.debias_weight * debias
    negative = row < 0  # before the cap or any absolute value
    if hp.debias_cap > 0:
        # A row whose correction outweighs c times its TD term keeps (1 - c) times the TD term.
        row = torch.where(hp.debias_weight * debias > hp.debias_cap * td,
                          (1 - hp.debias_cap) * td, row)
    if hp.abs_residual:
        row = row.abs()
    return row, td, debias, e, negative


class Metrics:
    """Per-seed sums over a logging interval, kept on the device until read."""

    NAMES = ("descent_loss", "ascent_loss", "mean_q", "td_term", "debias_term", "e2",
             "negative_rows")

    def __init__(self, seeds, device):
        self.sums = {k: torch.zeros(seeds, dtype=torch.float64, device=device)
                     for k in self.NAMES}
        self.max_abs_q = torch.zeros(seeds, dtype=torch.float64, device=device)
        self.descents = self.ascents = 0

    def read_and_reset(self):
        d, a = max(self.descents, 1), max(self.ascents, 1)
        out = {k: (v / (a if k == "ascent_loss" else d)).cpu().numpy() for k, v in
               self.sums.items()}
        out["xi_rms"] = np.sqrt(out.pop("e2"))
        out["max_abs_q"] = self.max_abs_q.cpu().numpy().copy()  # zeroed in place below
        for v in self.sums.values():
            v.zero_()
        self.max_abs_q.zero_()
        self.descents = self.ascents = 0
        return out


class OffGladiusSeeds:
    def __init__(self, data, seeds, hp, device, dtype=torch.float32):
        self.hp, self.seeds, self.device, self.dtype = hp, list(seeds), device, dtype
        S = len(self.seeds)

        def on_device(x, t=dtype):
            return torch.as_tensor(x, dtype=t, device=device)

        self.obs, self.next_obs = on_device(data.obs), on_device(data.next_obs)
        self.actions = on_device(data.actions, torch.int64)
        self.rewards, self.masks = on_device(data.rewards), on_device(data.masks)
        self.n = len(data)
        sizes = [data.obs_dim] + list(hp.hidden) + [data.num_actions]
        self.q = init_stacked_mlp(self.seeds, sizes, 2**0.5, 0, dtype, device)
        self.xi = init_stacked_mlp(self.seeds, sizes, 2**0.5, 1, dtype, device)
        opt = torch.optim.AdamW if hp.weight_decay > 0 else torch.optim.Adam
        self.opt_q = opt(self.q, lr=hp.lr_q, betas=ADAM_BETAS, eps=ADAM_EPS,
                         weight_decay=hp.weight_decay)
        self.opt_xi = opt(self.xi, lr=hp.lr_xi, betas=ADAM_BETAS, eps=ADAM_EPS,
                          weight_decay=hp.weight_decay)
        # One sampling generator per seed (its own stream), so no seed's batches depend on
        # the others'.
        self.samplers = [torch.Generator(device=device).manual_seed(int(s) * 3 + 2)
                         for s in self.seeds]
        self.iteration = 0
        self.metrics = Metrics(S, device)

    def sample(self, batches):
        """Indices (S, batches, B), uniform with replacement, each seed from its own stream."""
        idx = [torch.randint(0, self.n, (batches, self.hp.batch), generator=g,
                             device=self.device) for g in self.samplers]
        return torch.stack(idx)

    def gather(self, idx):
        return (self.obs[idx], self.actions[idx], self.rewards[idx], self.next_obs[idx],
                self.masks[idx])

    def step(self, optimizer, params, loss, lr):
        optimizer.zero_grad(set_to_none=False)
        loss.backward()
        if self.hp.grad_clip > 0:
            torch.nn.utils.clip_grad_value_(params, self.hp.grad_clip)
        for group in optimizer.param_groups:
            group["lr"] = lr
        optimizer.step()

    def ascent_step(self, idx, lr):
        s, a, _, s2, m = self.gather(idx)
        with torch.no_grad():
            v_next = soft_value(mlp_forward(self.q, s2), self.hp.lam)
        e = m * v_next - pick(mlp_forward(self.xi, s), a)
        per_seed = (e * e).mean(dim=1)
        # Seeds share no parameters: the sum's gradient is each seed's own.
        self.step(self.opt_xi, self.xi, per_seed.sum(), lr)
        self.metrics.sums["ascent_loss"] += per_seed.detach()
        self.metrics.ascents += 1

    def descent_loss(self, idx):
        """Per-seed descent loss (S,) with its graph, and the parts for the metrics."""
        s, a, r, s2, m = self.gather(idx)
        B = s.shape[1]
        q_all = mlp_forward(self.q, torch.cat([s, s2], dim=1))
        q_s, q_next = q_all[:, :B], q_all[:, B:]
        with torch.no_grad():
            xi_s = mlp_forward(self.xi, s)
        row, td, debias, e, negative = descent_rows(self.hp, q_s, q_next, xi_s, a, r, m)
        return row.mean(dim=1), (pick(q_s, a), q_s, td, debias, e, negative)

    def descent_step(self, idx, lr):
        per_seed, (q_sa, q_s, td, debias, e, negative) = self.descent_loss(idx)
        self.step(self.opt_q, self.q, per_seed.sum(), lr)
        sums = self.metrics.sums
        with torch.no_grad():
            sums["descent_loss"] += per_seed
            sums["mean_q"] += q_sa.mean(dim=1)
            sums["td_term"] += td.mean(dim=1)
            sums["debias_term"] += debias.mean(dim=1)
            sums["e2"] += (e * e).mean(dim=1)
            sums["negative_rows"] += negative.double().mean(dim=1)
            torch.maximum(self.metrics.max_abs_q, q_s.abs().amax(dim=(1, 2)).double(),
                           out=self.metrics.max_abs_q)
        self.metrics.descents += 1

    def train_iteration(self):
        hp = self.hp
        decay = 1.0 / (1.0 + hp.lr_decay * self.iteration)
        idx = self.sample(hp.xi_steps + 1)
        for k in range(hp.xi_steps):
            self.ascent_step(idx[:, k], hp.lr_xi * decay)
        self.descent_step(idx[:, hp.xi_steps], hp.lr_q * decay)
        self.iteration += 1

    @torch.no_grad()
    def greedy_actions(self, obs):
        """obs (S, d) -> argmax_a Q_k(obs_k, a) for every seed k."""
        x = torch.as_tensor(np.asarray(obs), dtype=self.dtype, device=self.device)
        return mlp_forward(self.q, x.unsqueeze(1)).squeeze(1).argmax(dim=-1).cpu().numpy()


# ---------------------------------------------------------------------------------------------
# Evaluation


def make_evaluator(env_id, seeds, data):
    """A function trainer -> per-seed mean greedy return, or None (said why) if unavailable."""
    try:
        import gymnasium
    except ImportError:
        print("note: evaluation needs gymnasium (pip install gymnasium); training goes on "
              "without eval_return", flush=True)
        return None
    if not env_id:
        print("note: the dataset names no environment; pass --env to evaluate; training goes "
              "on without eval_return", flush=True)
        return None
    try:
        envs = [gymnasium.make(env_id) for _ in range(seeds)]
    except (gymnasium.error.Error, ImportError) as e:  # e.g. Box2D missing for LunarLander
        print(f"note: gymnasium.make({env_id!r}) failed ({e}); training goes on without "
              "eval_return", flush=True)
        return None
    obs_space, act_space = envs[0].observation_space, envs[0].action_space
    if obs_space.shape != (data.obs_dim,) or getattr(act_space, "n", None) != data.num_actions:
        fail(f"--env {env_id} has observations {obs_space.shape} and actions {act_space}, but the "
             f"dataset has {data.obs_dim} observation values and {data.num_actions} actions; "
             "pass the dataset's environment")

    def evaluate(trainer, episodes):
        # Episode i of every seed starts from reset(seed=i); all seeds step together.
        returns = np.zeros((seeds, episodes))
        for i in range(episodes):
            obs = np.stack([env.reset(seed=i)[0] for env in envs])
            done = np.zeros(seeds, dtype=bool)
            while not done.all():
                actions = trainer.greedy_actions(obs)
                for k, env in enumerate(envs):
                    if done[k]:
                        continue
                    o, r, term, trunc, _ = env.step(int(actions[k]))
                    obs[k] = o
                    returns[k, i] += r
                    done[k] = term or trunc
        return returns.mean(axis=1)

    return evaluate


# ---------------------------------------------------------------------------------------------
# Self-test


def numpy_descent_loss(params, hp, s, a, r, s2, m, xi_sa):
    """One seed's descent loss in float64, written row by row in numpy (independent of torch)."""
    def forward(x):
        layers = len(params) // 2
        for i in range(layers):
            x = x @ params[2 * i] + params[2 * i + 1][0]
            if i + 1 < layers:
                x = np.maximum(x, 0.0)
        return x

    def rho_np(x):
        if hp.huber <= 0 or abs(x) <= hp.huber:
            return x * x
        return 2 * hp.huber * abs(x) - hp.huber**2

    q_s, q_n = forward(s), forward(s2)
    total = 0.0
    for i in range(len(a)):
        z = q_n[i] / hp.lam
        v = hp.lam * (z.max() + math.log(np.exp(z - z.max()).sum()))
        delta = r[i] + hp.gamma * m[i] * v - q_s[i, a[i]]
        e = m[i] * v - xi_sa[i]
        correction = hp.debias_weight * hp.gamma**2 * rho_np(e)
        if hp.debias_cap > 0 and correction > hp.debias_cap * rho_np(delta):
            total += (1 - hp.debias_cap) * rho_np(delta)
            continue
        row = rho_np(delta) - correction
        total += abs(row) if hp.abs_residual else row
    return total / len(a)


def synthetic_transitions(n, obs_dim, actions, seed):
    """Random transitions for the self-test (rewards in [-1, 0], 10% terminal)."""
    rng = np.random.default_rng(seed)
    return Transitions(rng.normal(size=(n, obs_dim)).astype(np.float32),
                       rng.integers(0, actions, n), -rng.random(n).astype(np.float32),
                       rng.normal(size=(n, obs_dim)).astype(np.float32),
                       (rng.random(n) > 0.1).astype(np.float32), actions, None)


def descent_gradient_error(hp, data, seeds):
    """Largest relative error, over seeds and parameters, of the batched first descent gradient
    (after the first iteration's xi steps) against central differences of numpy_descent_loss."""
    tr = OffGladiusSeeds(data, seeds, hp, torch.device("cpu"), torch.float64)
    # Zero biases put every row whose first layer is all negative exactly on a ReLU kink of the
    # next layer, where finite differences see half a slope: nonzero biases keep rows off it.
    g = torch.Generator().manual_seed(11)
    with torch.no_grad():
        for b in tr.q[1::2] + tr.xi[1::2]:
            b.copy_(0.1 * torch.randn(b.shape, generator=g, dtype=b.dtype))
    idx = tr.sample(hp.xi_steps + 1)
    for k in range(hp.xi_steps):
        tr.ascent_step(idx[:, k], hp.lr_xi)
    per_seed, _ = tr.descent_loss(idx[:, hp.xi_steps])
    grads = torch.autograd.grad(per_seed.sum(), tr.q)
    s, a, r, s2, m = (x.numpy() for x in tr.gather(idx[:, hp.xi_steps]))
    with torch.no_grad():
        xi_sa = pick(mlp_forward(tr.xi, tr.obs[idx[:, hp.xi_steps]]),
                     tr.actions[idx[:, hp.xi_steps]]).numpy()
    worst, h = 0.0, 1e-6
    for k in range(len(seeds)):
        p = [t[k].detach().numpy().copy() for t in tr.q]

        def loss(k=k, p=p):
            return numpy_descent_loss(p, hp, s[k], a[k], r[k], s2[k], m[k], xi_sa[k])

        if abs(loss() - per_seed[k].item()) > 1e-9 * max(1.0, abs(loss())):
            return math.inf  # the batched loss itself differs from the plain one
        for t, g in zip(p, grads):
            fd = np.zeros_like(t)
            for j in np.ndindex(t.shape):
                saved = t[j]
                t[j] = saved + h
                up = loss()
                t[j] = saved - h
                down = loss()
                t[j] = saved
                fd[j] = (up - down) / (2 * h)
            scale = max(np.abs(fd).max(), 1e-3)
            worst = max(worst, np.abs(fd - g[k].numpy()).max() / scale)
    return worst


def self_test():
    torch.manual_seed(0)
    checks, failures = 0, []
    data = synthetic_transitions(64, 3, 3, seed=1)
    tiny = {"batch": 16, "xi_steps": 2, "hidden": [5, 4], "lam": 0.5, "lr_q": 1e-2,
            "lr_xi": 1e-2}
    variants = {
        "paper": {},
        "plain residual (beta 0)": {"debias_weight": 0.0},
        "huber 0.3": {"huber": 0.3},
        "abs residual": {"abs_residual": True},
        "correction capped at half the TD term": {"debias_cap": 0.5},
        "capped at the TD term, with huber": {"debias_cap": 1.0, "huber": 0.3},
    }
    for name, extra in variants.items():
        err = descent_gradient_error(Hyper(**tiny, **extra), data, seeds=[3, 7])
        ok, checks = err < 1e-6, checks + 1
        detail = "the loss itself differs" if err == math.inf else f"max rel error {err:.2e}"
        print(f"descent gradient vs float64 finite differences, {name}: {detail} "
              f"{'ok' if ok else 'FAIL'}")
        if not ok:
            failures.append(f"gradient ({name})")
    # The check must catch a gradient that skips V(s') (a semi-gradient).
    err = descent_gradient_error(Hyper(**tiny, detach_next_value=True), data, seeds=[3, 7])
    caught, checks = err > 1e-3, checks + 1
    print(f"the same check on a semi-gradient (V(s') detached): max rel error {err:.2e} "
          f"{'caught' if caught else 'NOT CAUGHT'}")
    if not caught:
        failures.append("the gradient check misses a stop-gradient on V(s')")

    # Batched S seeds against each seed alone: parameters and metrics after a few iterations,
    # with every option on so each one's batching is covered.
    hp = Hyper(**tiny, grad_clip=0.05, weight_decay=1e-2, lr_decay=0.1, huber=1.0)
    seeds, iters = [0, 1, 5], 6
    group = OffGladiusSeeds(data, seeds, hp, torch.device("cpu"), torch.float64)
    for _ in range(iters):
        group.train_iteration()
    group_metrics = group.metrics.read_and_reset()
    worst = 0.0
    for k, seed in enumerate(seeds):
        alone = OffGladiusSeeds(data, [seed], hp, torch.device("cpu"), torch.float64)
        for _ in range(iters):
            alone.train_iteration()
        alone_metrics = alone.metrics.read_and_reset()
        for pg, pa in zip(group.q + group.xi, alone.q + alone.xi):
            worst = max(worst, (pg[k] - pa[0]).abs().max().item())
        for name, v in alone_metrics.items():
            worst = max(worst, abs(group_metrics[name][k] - v[0]))
    moved = max((p - p0).abs().max().item() for p, p0 in zip(
        group.q, init_stacked_mlp(seeds, [3, 5, 4, 3], 2**0.5, 0, torch.float64, "cpu")))
    ok, checks = worst < 1e-12 and moved > 1e-4, checks + 1
    print(f"{len(seeds)} seeds batched vs each alone, {iters} iterations: max difference "
          f"{worst:.2e} (parameters moved {moved:.2e}) {'ok' if ok else 'FAIL'}")
    if not ok:
        failures.append("batched seeds differ from single-seed runs")
    print(f"{checks - len(failures)} passed, {len(failures)} failed")
    return 1 if failures else 0


# ---------------------------------------------------------------------------------------------
# Command line


def parse_hidden(text):
    if text.strip().lower() == "none":
        return []
    try:
        widths = [int(w) for w in text.split(",")]
    except ValueError:
        fail(f"--hidden {text!r}: expected comma-separated widths such as 128,128, or none")
    if any(w <= 0 for w in widths):
        fail(f"--hidden {text!r}: every width must be positive")
    return widths


def build_parser():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--self-test", action="store_true", help="run the checks and exit")
    p.add_argument("--dataset", help="Minari dataset folder, its data/ folder or main_data.hdf5")
    p.add_argument("--out", help="CSV file to write")
    p.add_argument("--env", help="environment id (default: the dataset's metadata)")
    p.add_argument("--device", default="cpu", choices=["cpu", "cuda"])
    p.add_argument("--seeds", type=int, default=1, help="number of seeds trained together")
    p.add_argument("--seed", type=int, default=0, help="first seed")
    p.add_argument("--iters", type=int, help="iterations (default: the paper's for the env)")
    p.add_argument("--log-every", type=int, default=1000)
    p.add_argument("--eval-every", type=int, default=0, help="0: no evaluation")
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--xi-steps", type=int)
    p.add_argument("--lr-q", type=float)
    p.add_argument("--lr-xi", type=float)
    p.add_argument("--lam", type=float, help="soft-max temperature lambda")
    p.add_argument("--batch", type=int, default=1024)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--hidden", default="128,128")
    p.add_argument("--debias-weight", type=float, default=1.0,
                   help="beta: weight of the xi term (1 the paper, 0 plain residual gradient)")
    p.add_argument("--huber", type=float, default=0.0, help="kappa of rho (0: squared)")
    p.add_argument("--abs-residual", action="store_true",
                   help="per-row loss |rho(delta) - beta gamma^2 rho(e)|")
    p.add_argument("--debias-cap", type=float, default=0.0,
                   help="c: a row whose correction exceeds c rho(delta) takes (1 - c) rho(delta)")
    p.add_argument("--grad-clip", type=float, default=0.0, help="elementwise gradient clip")
    p.add_argument("--weight-decay", type=float, default=0.0, help="decoupled (AdamW)")
    p.add_argument("--lr-decay", type=float, default=0.0, help="k of lr / (1 + k t)")
    p.add_argument("--threads", type=int, help="torch CPU threads")
    return p


def check_args(a):
    positive = {"--seeds": a.seeds, "--log-every": a.log_every, "--batch": a.batch,
                "--eval-episodes": a.eval_episodes}
    for flag, v in positive.items():
        if v <= 0:
            fail(f"{flag} is {v}; it must be positive")
    for flag, v in {"--iters": a.iters, "--xi-steps": a.xi_steps}.items():
        if v is not None and v < 0:
            fail(f"{flag} is {v}; it must be at least 0")
    for flag, v in {"--lr-q": a.lr_q, "--lr-xi": a.lr_xi, "--lam": a.lam}.items():
        if v is not None and not v > 0:
            fail(f"{flag} is {v}; it must be positive")
    for flag in ("eval_every", "huber", "grad_clip", "weight_decay", "lr_decay", "seed"):
        if getattr(a, flag) < 0:
            fail(f"--{flag.replace('_', '-')} is {getattr(a, flag)}; it must be at least 0")
    if not 0 < a.gamma <= 1:
        fail(f"--gamma is {a.gamma}; it must lie in (0, 1]")
    if not 0 <= a.debias_cap <= 1:
        fail(f"--debias-cap is {a.debias_cap}; it must lie in [0, 1] (0: off)")
    if a.device == "cuda" and not torch.cuda.is_available():
        fail("--device cuda: torch sees no CUDA device; use --device cpu")


def main():
    a = build_parser().parse_args()
    if a.self_test:
        sys.exit(self_test())
    if not a.dataset or not a.out:
        fail("--dataset and --out are required (or --self-test)")
    check_args(a)
    out = Path(a.out)
    if not out.parent.is_dir():
        fail(f"--out {out}: its folder {out.parent} does not exist")
    if a.threads:
        torch.set_num_threads(a.threads)
    data = load_minari(a.dataset)
    env_id = a.env or data.env_id
    if env_id in PAPER_DEFAULTS:
        iters, xi_steps, lr_q, lr_xi, lam = PAPER_DEFAULTS[env_id]
        print(f"using the paper's {env_id} defaults (Appendix B.2)")
    else:
        iters, xi_steps, lr_q, lr_xi, lam = GENERIC_DEFAULTS
        print(f"note: no paper defaults for {env_id or 'an unnamed environment'}; using "
              "gladius's generic ones")
    def pick_(given, default):
        return default if given is None else given

    hp = Hyper(gamma=a.gamma, batch=a.batch, xi_steps=pick_(a.xi_steps, xi_steps),
               lr_q=pick_(a.lr_q, lr_q), lr_xi=pick_(a.lr_xi, lr_xi), lam=pick_(a.lam, lam),
               hidden=parse_hidden(a.hidden), debias_weight=a.debias_weight, huber=a.huber,
               abs_residual=a.abs_residual, debias_cap=a.debias_cap, grad_clip=a.grad_clip,
               weight_decay=a.weight_decay, lr_decay=a.lr_decay)
    iters = pick_(a.iters, iters)
    seeds = list(range(a.seed, a.seed + a.seeds))
    device = torch.device(a.device)
    if a.env and data.env_id and a.env != data.env_id:
        print(f"note: --env {a.env} but the dataset names {data.env_id}; using {a.env}")
    evaluate = make_evaluator(env_id, len(seeds), data) if a.eval_every > 0 else None

    trainer = OffGladiusSeeds(data, seeds, hp, device)
    plural = "s" if len(seeds) > 1 else ""
    print(f"training Off-GLADIUS on {len(data)} transitions (obs {data.obs_dim}, "
          f"{data.num_actions} actions, hidden {hp.hidden}), {len(seeds)} seed{plural} on "
          f"{device}: "
          f"{iters} iterations, xi_steps {hp.xi_steps}, lr_q {hp.lr_q}, lr_xi {hp.lr_xi}, "
          f"lambda {hp.lam}, beta {hp.debias_weight}, huber {hp.huber}, "
          f"abs {hp.abs_residual}, cap {hp.debias_cap}, clip {hp.grad_clip}, wd {hp.weight_decay}, "
          f"lr_decay {hp.lr_decay}", flush=True)
    partial = out.with_name(out.name + ".partial")
    start = time.time()
    try:
        with open(partial, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(CSV_COLUMNS)
            while trainer.iteration < iters:
                trainer.train_iteration()
                it = trainer.iteration
                # As gladius: a row every log_every iterations, at the end and at every
                # evaluation (eval_every iterations), so evaluations land exactly there.
                eval_now = evaluate is not None and it % a.eval_every == 0
                if it % a.log_every and it != iters and not eval_now:
                    continue
                m = trainer.metrics.read_and_reset()
                elapsed = time.time() - start
                returns = evaluate(trainer, a.eval_episodes) if eval_now else None
                for k, seed in enumerate(seeds):
                    writer.writerow([it, seed] + [f"{m[c][k]:.9g}" for c in CSV_COLUMNS[2:-2]] +
                                    [f"{elapsed:.3f}",
                                     "" if returns is None else f"{returns[k]:.6g}"])
                f.flush()
                inflated = int((m["mean_q"] > 0).sum())
                print(f"iter {it}: mean_q median {np.median(m['mean_q']):.4g}, "
                      f"{inflated}/{len(seeds)} seeds with mean_q > 0, descent_loss median "
                      f"{np.median(m['descent_loss']):.4g}"
                      + ("" if returns is None else f", eval_return mean {returns.mean():.4g}")
                      + f" ({elapsed:.1f} s)", flush=True)
    except KeyboardInterrupt:
        partial.unlink(missing_ok=True)
        fail("interrupted; no CSV written")
    partial.replace(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
